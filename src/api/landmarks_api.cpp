// landmarks.hpp: the paper's leave-one-label-out study (section IV-C, Table III).
#include <fmt/format.h>

#include <algorithm>
#include <utility>

#include "api/internal.hpp"
#include "descriptor/scene_encoder.hpp"
#include "fmloc/landmarks.hpp"
#include "landmarks/landmark_study.hpp"

namespace fmloc {
namespace {

std::vector<StudyFrame> study_frames(std::span<const FrameDescription> descriptions, std::span<const Pose> poses,
                                     const RoomTable& rooms) {
  std::vector<StudyFrame> out;
  for (std::size_t i = 0; i < descriptions.size(); ++i) {
    const auto room = std::ranges::find(rooms.labels, descriptions[i].room);
    out.push_back({descriptions[i].cosines,
                   descriptions[i].room.empty() ? -1 : static_cast<int>(room - rooms.labels.begin()), poses[i].t});
  }
  return out;
}

std::vector<Pose> query_poses(const Sequence& queries) {
  std::vector<Pose> poses;
  for (const Frame& f : queries.frames) {
    if (!f.pose) throw Error(fmt::format("{}: query \"{}\" has no pose; the study needs them", queries.dir.string(), f.name));
    poses.push_back(*f.pose);
  }
  return poses;
}

std::vector<FrameDescription> describe(const Localizer::Impl& l, const Sequence& queries) {
  return l.gather(image_inputs(queries.frames), 0, false).descriptions;
}

// The mean distance from each query to its rank-1 reference.
double mean_error(const Localizer::Impl& l, const MatchOptions& options, std::span<const FrameDescription> described,
                  std::span<const Pose> poses) {
  const MapMatcher matcher(l.queries->map(), options, l.queries->room_embedder());
  double sum = 0;
  for (std::size_t q = 0; q < described.size(); ++q) {
    const std::vector<Match> best = matcher.top(described[q], l.queries->room_embedding(described[q]), 1);
    sum += translation_distance(poses[q], *l.queries->map().frames[best.front().reference].frame.pose);
  }
  return sum / described.size();
}

void require_reference_poses(const LoadedMap& map) {
  for (const StoredFrame& f : map.frames)
    if (!f.frame.pose) throw Error(fmt::format("map frame \"{}\" has no pose; the study needs them", f.frame.name));
}

}  // namespace

LandmarkStudyResult learn_landmarks(const Localizer& localizer, const Sequence& queries, const LandmarkOptions& options) {
  const Localizer::Impl& l = LocalizerAccess::impl(localizer);
  const LoadedMap& map = l.queries->map();
  require_reference_poses(map);
  std::vector<Pose> reference_poses;
  std::vector<FrameDescription> references;
  for (const StoredFrame& f : map.frames) {
    reference_poses.push_back(*f.frame.pose);
    references.push_back(*f.description);
  }
  const std::vector<Pose> poses = query_poses(queries);
  const std::vector<FrameDescription> learned = describe(l, queries);

  RoomTable rooms;
  for (const std::vector<FrameDescription>* described : {&std::as_const(references), &learned})
    for (const FrameDescription& d : *described)
      if (!d.room.empty() && std::ranges::find(rooms.labels, d.room) == rooms.labels.end())
        rooms.add(d.room, l.queries->room_embedding(d));
  const MatchOptions& match = l.matcher->options();
  const LandmarkStudy study = landmark_study(study_frames(references, reference_poses, rooms),
                                             study_frames(learned, poses, rooms), rooms,
                                             {map.settings.logit_scale_exp, match.top_k, match.theta},
                                             l.options.engine.threads);
  LandmarkStudyResult result;
  result.labels = l.labels;
  result.baseline_error_m = study.baseline_error_m;
  result.error_without_m = study.error_without_m;
  for (const int label : select_landmarks(study, options.min_gain)) result.landmarks.push_back(l.labels[label]);
  result.queries = static_cast<int>(learned.size());
  result.references = static_cast<int>(references.size());
  return result;
}

LandmarkTest test_landmarks(const Localizer& localizer, const Sequence& queries, const std::vector<std::string>& landmarks) {
  const Localizer::Impl& l = LocalizerAccess::impl(localizer);
  require_reference_poses(l.queries->map());
  const std::vector<Pose> poses = query_poses(queries);
  const std::vector<FrameDescription> tested = describe(l, queries);
  MatchOptions options = l.matcher->options();
  options.landmarks.reset();
  LandmarkTest test;
  test.queries = static_cast<int>(tested.size());
  test.error_all_labels_m = mean_error(l, options, tested, poses);
  options.landmarks = landmark_ids(landmarks, l.queries->map().labels, "landmarks");
  test.error_landmarks_m = mean_error(l, options, tested, poses);
  return test;
}

}  // namespace fmloc
