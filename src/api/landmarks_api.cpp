// landmarks.hpp: the landmark study (section IV-C, Table III), landmark files and label suggestions.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include "api/internal.hpp"
#include "descriptor/label_list.hpp"
#include "descriptor/scene_encoder.hpp"
#include "fmloc/core.hpp"
#include "fmloc/landmarks.hpp"
#include "io/text.hpp"
#include "landmarks/landmark_study.hpp"
#include "io/names.hpp"

namespace fmloc {
namespace {

std::vector<Pose> query_poses(const Sequence& queries) {
  std::vector<Pose> poses;
  for (const Frame& f : queries.frames) {
    if (!f.pose) throw Error(fmt::format("{}: query \"{}\" has no pose; the study needs them", queries.dir.string(), f.name));
    poses.push_back(*f.pose);
  }
  return poses;
}

std::vector<FrameDescription> describe(const Localizer::Impl& l, const Sequence& queries) {
  return l.gather(image_inputs(queries.frames), 0, {}).descriptions;
}

void require_reference_poses(const LoadedMap& map) {
  for (const StoredFrame& f : map.frames)
    if (!f.frame.pose) throw Error(fmt::format("map frame \"{}\" has no pose; the study needs them", f.frame.name));
}

// What the study runs on: the references, the queries (the learning ones first, then those held
// out) and the rooms of both.
struct StudyInput {
  std::vector<StudyFrame> references, queries;
  RoomTable rooms;
  StudySettings settings;
};

StudyInput study_input(const Localizer::Impl& l, std::span<const FrameDescription> queries, std::span<const Pose> poses) {
  const LoadedMap& map = l.queries->map();
  require_reference_poses(map);
  StudyInput input;
  const auto study_frame = [&](const FrameDescription& d, const Pose& pose) {
    int room = -1;
    if (!d.room.empty()) {
      const auto known = std::ranges::find(input.rooms.labels, d.room);
      room = known != input.rooms.labels.end() ? static_cast<int>(known - input.rooms.labels.begin())
                                               : input.rooms.add(d.room, l.queries->room_embedding(d));
    }
    return StudyFrame{d.cosines, room, pose.t};
  };
  for (const StoredFrame& f : map.frames) input.references.push_back(study_frame(*f.description, *f.frame.pose));
  for (std::size_t q = 0; q < queries.size(); ++q) input.queries.push_back(study_frame(queries[q], poses[q]));
  const MatchOptions& match = l.matcher->options();
  input.settings = {.logit_scale_exp = map.settings.logit_scale_exp,
                    .k = match.top_k,
                    .theta = match.theta,
                    .rule = match.landmark_rule,
                    .empty = match.landmark_empty};
  return input;
}

LandmarkTest landmark_test(const StudyError& all, const StudyError& landmarks, int queries, int references) {
  return {all.mean_error_m,        landmarks.mean_error_m,       queries,
          references,              landmarks.unknown,            landmarks.emptied_queries,
          landmarks.emptied_references};
}

// The search on the learning queries, and the landmarks tested on them and on those held out.
LandmarkStudyResult run_study(const Localizer::Impl& l, const StudyInput& input, const LandmarkOptions& options) {
  options.check();
  const int count = static_cast<int>(input.queries.size());
  int learning = count;
  if (options.holdout > 0) {
    learning = static_cast<int>(std::lround(count * (1 - options.holdout)));
    if (learning < 1 || learning >= count)
      throw Error(fmt::format("LandmarkOptions::holdout {} leaves none of the {} queries to {}", options.holdout, count,
                              learning < 1 ? "learn on" : "test on"));
  }
  const std::span<const StudyFrame> queries(input.queries), learn = queries.first(learning),
                                    test = queries.subspan(learning);
  const int threads = l.options.engine.threads;

  LandmarkStudyResult result;
  result.labels = l.labels;
  result.rule = input.settings.rule;
  result.empty = input.settings.empty;
  result.search = options.search;
  result.min_gain = options.min_gain;
  result.queries = learning;
  result.references = static_cast<int>(input.references.size());
  std::vector<int> landmarks;
  StudyError baseline;
  std::vector<StudyError> without;
  if (options.search == LandmarkSearch::LeaveOneOut) {
    const LandmarkStudy study = landmark_study(input.references, learn, input.rooms, input.settings, threads);
    landmarks = select_landmarks(study, options.min_gain);
    baseline = study.baseline;
    without = study.without;
  } else {
    const Elimination search =
        greedy_elimination(input.references, learn, input.rooms, input.settings, options.min_gain, threads);
    landmarks = search.kept;
    baseline = search.baseline;
    without = search.first_pass;
    for (const EliminationStep& step : search.steps)
      result.steps.push_back({l.labels[step.removed], step.error.mean_error_m});
  }
  result.baseline_error_m = baseline.mean_error_m;
  for (const StudyError& e : without) result.error_without_m.push_back(e.mean_error_m);
  for (const int label : landmarks) result.landmarks.push_back(l.labels[label]);

  const auto tested = [&](std::span<const StudyFrame> on, const StudyError& all) {
    const StudyError with = landmarks.empty() ? all
                                              : study_error(input.references, on, input.rooms, input.settings,
                                                            landmarks, threads);
    return landmark_test(all, with, static_cast<int>(on.size()), result.references);
  };
  // Without landmarks nothing is filtered: the error is the one with every label.
  result.learning = tested(learn, baseline);
  if (!test.empty()) {
    std::vector<int> every(l.labels.size());
    std::iota(every.begin(), every.end(), 0);
    result.held_out = tested(test, study_error(input.references, test, input.rooms, input.settings, every, threads));
  }
  return result;
}

}  // namespace

std::string_view landmark_search_name(LandmarkSearch search) {
  return search == LandmarkSearch::Greedy ? "greedy" : "leave-one-out";
}

LandmarkSearch parse_landmark_search(std::string_view name) {
  return parse_name(name, {LandmarkSearch::LeaveOneOut, LandmarkSearch::Greedy}, landmark_search_name, "landmark search");
}

LandmarkStudyResult learn_landmarks(const Localizer& localizer, const Sequence& queries, const LandmarkOptions& options) {
  options.check();
  const Localizer::Impl& l = LocalizerAccess::impl(localizer);
  require_reference_poses(l.queries->map());
  const std::vector<Pose> poses = query_poses(queries);
  return run_study(l, study_input(l, describe(l, queries), poses), options);
}

LandmarkStudyResult learn_landmarks_from_map(const Localizer& localizer, const LandmarkOptions& options) {
  options.check();
  const Localizer::Impl& l = LocalizerAccess::impl(localizer);
  const LoadedMap& map = l.queries->map();
  require_reference_poses(map);
  std::vector<FrameDescription> references;
  std::vector<Pose> poses;
  for (const StoredFrame& f : map.frames) {
    references.push_back(*f.description);
    poses.push_back(*f.frame.pose);
  }
  for (std::size_t r = 0; r < poses.size(); ++r)
    if (std::ranges::none_of(poses, [&](const Pose& p) { return translation_distance(poses[r], p) > options.exclude_radius; }))
      throw Error(fmt::format("LandmarkOptions::exclude_radius: map frame \"{}\" has no other reference farther than "
                              "{} m from it",
                              map.frames[r].frame.name, options.exclude_radius));
  StudyInput input = study_input(l, references, poses);
  input.settings.exclude_radius_m = options.exclude_radius;
  return run_study(l, input, options);
}

LandmarkTest test_landmarks(const Localizer& localizer, const Sequence& queries, const std::vector<std::string>& landmarks) {
  const Localizer::Impl& l = LocalizerAccess::impl(localizer);
  const LoadedMap& map = l.queries->map();
  require_reference_poses(map);
  const std::vector<Pose> poses = query_poses(queries);
  const std::vector<FrameDescription> tested = describe(l, queries);
  MatchOptions options = l.matcher->options();
  options.landmarks.reset();
  LandmarkTest test;
  test.queries = static_cast<int>(tested.size());
  test.references = static_cast<int>(map.frames.size());
  // The mean distance from each query the matcher does not refuse to its rank-1 reference.
  const auto mean_error = [&](const MapMatcher& matcher) {
    double sum = 0;
    int localized = 0;
    for (std::size_t q = 0; q < tested.size(); ++q) {
      if (matcher.refuses(tested[q])) continue;
      const std::vector<Match> best = matcher.top(tested[q], l.queries->room_embedding(tested[q]), 1);
      sum += translation_distance(poses[q], *map.frames[best.front().reference].frame.pose);
      ++localized;
    }
    return localized > 0 ? sum / localized : std::nan("");
  };
  test.error_all_labels_m = mean_error(MapMatcher(map, options, l.queries->room_embedder()));
  if (!landmarks.empty()) options.landmarks = landmark_ids(landmarks, map.labels, "landmarks");
  const MapMatcher filtered(map, options, l.queries->room_embedder());
  test.error_landmarks_m = mean_error(filtered);
  test.emptied_references = filtered.emptied_references();
  for (const FrameDescription& d : tested) {
    test.emptied_queries += filtered.query_objects(d).emptied;
    test.unknown += filtered.refuses(d);
  }
  return test;
}

}  // namespace fmloc
