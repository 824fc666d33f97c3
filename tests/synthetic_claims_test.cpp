// FM-Loc's claims (paper, sections III and IV-C) on the synthetic office floor, with the whole
// pipeline run in-process as `fmloc demo` runs it: the simulated sensor as the encoder, build_map on
// a temporary map file with the default settings, the built-in room proposer and grounding, the map
// matcher, and the landmark study. Each test prints the numbers it judges.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>

#include "descriptor/describer.hpp"
#include "descriptor/label_list.hpp"
#include "landmarks/landmark_study.hpp"
#include "localize/map_matcher.hpp"
#include "map/map_builder.hpp"
#include "map/room_proposers.hpp"
#include "map/map_labels.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

double planar_distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1]);
}

double heading_difference_deg(const SimFrame& a, const SimFrame& b) {
  return std::abs(std::remainder(frame_yaw(a) - frame_yaw(b), 2 * std::numbers::pi)) * 180 / std::numbers::pi;
}

Sequence sequence_of(const std::vector<SimFrame>& run) {
  Sequence sequence;
  for (const SimFrame& f : run) sequence.frames.push_back({f.name, f.name, Pose{f.t, f.q}, f.room});
  return sequence;
}

// The settings `fmloc map build` uses by default.
MapSettings default_settings() {
  MapSettings s;
  s.model_source = std::string(kSyntheticModel);
  s.prompt_template = "a photo of a {}";
  s.room_prompt_template = std::string(kDefaultRoomPrompt);
  s.room_vocabulary = read_label_file(test::repo_data_dir() / "room_labels.txt");
  s.room_proposer = vocabulary_proposer_identity(s.room_vocabulary.size(), s.room_candidates);
  s.room_embedding_source = "the vision-language model's text encoder (the --prompt of each room label)";
  return s;
}

// The pipeline, run once for all tests: the map of the reference run, the query run described as
// `fmloc localize` describes it, and each query's rank-1 reference.
struct Pipeline {
  SyntheticWorld world = SyntheticWorld::office_floor();
  LoadedMap map;
  std::vector<FrameDescription> queries;
  std::map<std::string, std::vector<float>> room_embeddings;  // every room label chosen, by text
  std::vector<int> matched;                                    // per query

  Pipeline() {
    SimulatedSceneEncoder encoder(world);
    const test::TempDir dir;
    build_map({dir / "map.sqlite", sequence_of(world.reference_run()), default_settings(), world.labels()}, encoder,
              {});
    map = LoadedMap::load(dir / "map.sqlite");
    const MapSettings& s = map.settings;
    const std::unique_ptr<RoomProposer> proposer = make_room_proposer(s, map.labels, map.room_labels, nullptr);
    Describer describer(encoder, *proposer, label_texts(map.labels), embedding_matrix(map.labels, s.embedding_dim),
                        embeddings_by_text(map.room_labels), {s.prompt_template, s.room_prompt_template, s.top_k});
    queries = describer.describe(image_inputs(sequence_of(world.query_run()).frames));
    room_embeddings = describer.room_embeddings();

    MatchOptions options;
    options.top_k = s.top_k;
    options.theta = s.theta;
    options.top_n = 1;
    const MapMatcher matcher(map, options, [&](const std::string& room) { return room_embeddings.at(room); });
    for (const FrameDescription& d : queries) matched.push_back(matcher.localize(d, room_embeddings.at(d.room)).front().reference);
  }

  int query_count() const { return static_cast<int>(queries.size()); }
  const SimFrame& query(int q) const { return world.query_run()[static_cast<std::size_t>(q)]; }
  const SimFrame& reference(int r) const { return world.reference_run()[static_cast<std::size_t>(r)]; }
  const SimFrame& match(int q) const { return reference(matched[static_cast<std::size_t>(q)]); }
  double label_gain(const LandmarkStudy& study, const std::string& label) const {
    const auto l = static_cast<std::size_t>(std::ranges::find(map.labels, label, &MapLabel::text) - map.labels.begin());
    return study.error_without_m.at(l) - study.baseline_error_m;
  }

  // The landmark study of `fmloc landmarks learn` on the query run.
  LandmarkStudy study() const {
    RoomTable rooms;
    for (const auto& [text, embedding] : room_embeddings) rooms.add(text, embedding);
    const auto room_of = [&](const FrameDescription& d) {
      return static_cast<int>(std::ranges::find(rooms.labels, d.room) - rooms.labels.begin());
    };
    std::vector<StudyFrame> references, study_queries;
    for (const StoredFrame& f : map.frames)
      references.push_back({f.description->cosines, room_of(*f.description), f.frame.pose->t});
    for (int q = 0; q < query_count(); ++q)
      study_queries.push_back({queries[static_cast<std::size_t>(q)].cosines, room_of(queries[static_cast<std::size_t>(q)]),
                               query(q).t});
    return landmark_study(references, study_queries, rooms, {map.settings.logit_scale_exp, map.settings.top_k,
                                                             map.settings.theta});
  }
};

const Pipeline& pipeline() {
  static const Pipeline p;
  return p;
}

// The labels all of whose objects are of `kind`.
std::set<std::string> labels_of_kind(const SyntheticWorld& world, ObjectKind kind) {
  std::set<std::string> out;
  for (const WorldObject& o : world.objects())
    if (o.kind == kind) out.insert(o.label);
  for (const WorldObject& o : world.objects())
    if (o.kind != kind) out.erase(o.label);
  return out;
}

TEST(SyntheticClaims, LocalizationIsFarBetterThanARandomMatch) {
  const Pipeline& p = pipeline();
  double error = 0, random = 0;
  int same_room = 0, room_right = 0;
  for (int q = 0; q < p.query_count(); ++q) {
    error += planar_distance(p.query(q).t, p.match(q).t);
    // A random match's expected error: the mean distance to every reference.
    for (const SimFrame& r : p.world.reference_run()) random += planar_distance(p.query(q).t, r.t) / p.map.frames.size();
    same_room += p.match(q).room == p.query(q).room;
    room_right += p.queries[static_cast<std::size_t>(q)].room == p.query(q).room;
  }
  error /= p.query_count();
  random /= p.query_count();
  std::printf("[claim a] mean error %.2f m, a random match's %.2f m; match in the query's room %d of %d, room label "
              "right %d\n",
              error, random, same_room, p.query_count(), room_right);
  EXPECT_LT(error, random / 2);
}

TEST(SyntheticClaims, MatchedReferencesShareTheQuerysViewpoint) {
  // S_obj rewards similar apparent sizes, so of the references a query could match, it prefers
  // those looking the same way. Over the queries matched in their own room, the heading difference
  // to the match is compared with its mean over (1) every reference of that room and (2) the
  // references of that room about as far from the query as the match (within 1 m of that
  // distance), which takes the position out of the comparison.
  const Pipeline& p = pipeline();
  double to_match = 0, to_room = 0, to_ring = 0;
  int counted = 0;
  for (int q = 0; q < p.query_count(); ++q) {
    const SimFrame &query = p.query(q), &match = p.match(q);
    if (match.room != query.room) continue;
    const double match_distance = planar_distance(query.t, match.t);
    double room_sum = 0, ring_sum = 0;
    int room_count = 0, ring_count = 0;
    for (const SimFrame& r : p.world.reference_run()) {
      if (r.room != query.room) continue;
      room_sum += heading_difference_deg(query, r);
      ++room_count;
      if (std::abs(planar_distance(query.t, r.t) - match_distance) <= 1) {
        ring_sum += heading_difference_deg(query, r);
        ++ring_count;
      }
    }
    to_match += heading_difference_deg(query, match);
    to_room += room_sum / room_count;
    to_ring += ring_sum / ring_count;  // the match itself is in the ring
    ++counted;
  }
  std::printf("[claim b] %d queries matched in their room; mean heading difference to the match %.1f deg, to a "
              "reference of the room %.1f deg, to one as far away as the match %.1f deg\n",
              counted, to_match / counted, to_room / counted, to_ring / counted);
  EXPECT_GE(counted, p.query_count() * 3 / 4);
  EXPECT_LT(to_match, to_room / 2);
  EXPECT_LT(to_match, to_ring * 0.75);
}

TEST(SyntheticClaims, LandmarkLearningRanksStaticUniqueObjectsAboveMovableOnes) {
  const Pipeline& p = pipeline();
  const LandmarkStudy study = p.study();
  const std::vector<int> landmarks = select_landmarks(study);
  const std::set<std::string> unique = labels_of_kind(p.world, ObjectKind::StaticUnique),
                              movable = labels_of_kind(p.world, ObjectKind::Movable);
  const auto mean_gain = [&](const std::set<std::string>& labels) {
    double sum = 0;
    for (const std::string& label : labels) sum += p.label_gain(study, label);
    return sum / static_cast<double>(labels.size());
  };
  std::printf("[claim c] error with every label %.2f m; mean increase when removed: %zu static unique labels %+.3f m, "
              "%zu movable labels %+.3f m\n  landmarks:",
              study.baseline_error_m, unique.size(), mean_gain(unique), movable.size(), mean_gain(movable));
  for (const int l : landmarks) {
    const std::string& label = p.map.labels[static_cast<std::size_t>(l)].text;
    std::printf(" %s (%+.2f)", label.c_str(), p.label_gain(study, label));
  }
  std::printf("\n  movable:");
  for (const std::string& label : movable) std::printf(" %s (%+.2f)", label.c_str(), p.label_gain(study, label));
  std::printf("\n");
  ASSERT_GE(unique.size(), 6u);
  ASSERT_GE(movable.size(), 4u);
  EXPECT_GT(mean_gain(unique), mean_gain(movable));
  EXPECT_FALSE(landmarks.empty());
  for (const int l : landmarks) EXPECT_FALSE(movable.contains(p.map.labels[static_cast<std::size_t>(l)].text));
}

}  // namespace
}  // namespace fmloc
