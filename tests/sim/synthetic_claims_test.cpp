// FM-Loc's claims (paper, sections III and IV-C) on the synthetic office floor, with the whole
// pipeline run in-process as `fmloc demo` runs it: the simulated sensor as the encoder, build_map on
// a temporary map file with the default settings, the built-in room proposer and grounding, the map
// matcher, and the landmark study. Each test prints the numbers it judges.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include "descriptor/scene_encoders.hpp"
#include "fmloc/landmarks.hpp"
#include "sim/synthetic.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "sim/synthetic_world.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

double planar_distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1]);
}

double heading_difference_deg(const SimFrame& a, const SimFrame& b) {
  return std::abs(std::remainder(frame_yaw(a) - frame_yaw(b), 2 * std::numbers::pi)) * 180 / std::numbers::pi;
}

// The pipeline, run once for all tests through the public API, as `fmloc demo` runs it: the map of
// the reference run with the default settings, the query run localized against it, and the
// landmark study of `fmloc landmarks learn`. The world itself is the ground truth.
struct Pipeline {
  SyntheticWorld world = SyntheticWorld::office_floor();
  test::TempDir dir;
  std::vector<Localization> localized;  // per query
  std::vector<int> matched;             // per query: the rank-1 reference
  LandmarkStudyResult study;
  SyntheticSequences sequences;

  Pipeline() {
    sequences = write_synthetic_world(dir.path());
    build_map(sequences.reference, dir / "map.sqlite", {.model = kSyntheticModel, .labels = sequences.labels});
    const Map map = Map::open(dir / "map.sqlite");
    const Localizer localizer(map, {.top_n = 1});
    const Sequence queries = read_sequence(sequences.query, {.require_image_files = false});
    localized = localizer.localize(image_inputs(queries.frames));
    const std::vector<Frame> references = map.frames();
    for (const Localization& l : localized)
      matched.push_back(static_cast<int>(std::ranges::find(references, l.matches.at(0).reference, &Frame::name) -
                                         references.begin()));
    study = learn_landmarks(localizer, queries);
  }

  int query_count() const { return static_cast<int>(localized.size()); }
  const SimFrame& query(int q) const { return world.query_run()[static_cast<std::size_t>(q)]; }
  const SimFrame& reference(int r) const { return world.reference_run()[static_cast<std::size_t>(r)]; }
  const SimFrame& match(int q) const { return reference(matched[static_cast<std::size_t>(q)]); }
  double label_gain(const std::string& label) const {
    const auto l = static_cast<std::size_t>(std::ranges::find(study.labels, label) - study.labels.begin());
    return study.error_without_m.at(l) - study.baseline_error_m;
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
    for (const SimFrame& r : p.world.reference_run())
      random += planar_distance(p.query(q).t, r.t) / p.world.reference_run().size();
    same_room += p.match(q).room == p.query(q).room;
    room_right += p.localized[static_cast<std::size_t>(q)].room == p.query(q).room;
  }
  error /= p.query_count();
  random /= p.query_count();
  std::printf("[claim a] mean error %.2f m, a random match's %.2f m; match in the query's room %d of %d, room label "
              "right %d\n",
              error, random, same_room, p.query_count(), room_right);
  EXPECT_LT(error, random / 2);
  // docs/guide.md's room detection of 86 % (the room label is right for 88): at least 80 % each.
  EXPECT_GE(5 * same_room, 4 * p.query_count());
  EXPECT_GE(5 * room_right, 4 * p.query_count());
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
  const LandmarkStudyResult& study = p.study;
  const std::set<std::string> unique = labels_of_kind(p.world, ObjectKind::StaticUnique),
                              movable = labels_of_kind(p.world, ObjectKind::Movable);
  const auto mean_gain = [&](const std::set<std::string>& labels) {
    double sum = 0;
    for (const std::string& label : labels) sum += p.label_gain(label);
    return sum / static_cast<double>(labels.size());
  };
  std::printf("[claim c] error with every label %.2f m; mean increase when removed: %zu static unique labels %+.3f m, "
              "%zu movable labels %+.3f m\n  landmarks:",
              study.baseline_error_m, unique.size(), mean_gain(unique), movable.size(), mean_gain(movable));
  for (const std::string& label : study.landmarks) std::printf(" %s (%+.2f)", label.c_str(), p.label_gain(label));
  std::printf("\n  movable:");
  for (const std::string& label : movable) std::printf(" %s (%+.2f)", label.c_str(), p.label_gain(label));
  std::printf("\n");
  ASSERT_GE(unique.size(), 6u);
  ASSERT_GE(movable.size(), 4u);
  EXPECT_GT(mean_gain(unique), mean_gain(movable));
  EXPECT_FALSE(study.landmarks.empty());
  for (const std::string& label : study.landmarks) EXPECT_FALSE(movable.contains(label)) << label;
}

// What the study reports for removing one label is what localizing with every other label as the
// landmarks gives, under each rule and choice for empty descriptors: the study predicts the filter.
TEST(SyntheticClaims, TheStudysErrorWithoutALabelIsTheFiltersError) {
  const Pipeline& p = pipeline();
  const Map map = Map::open(p.dir / "map.sqlite");
  const Sequence queries = read_sequence(p.sequences.query, {.require_image_files = false});
  std::mt19937 random(3);
  for (const LandmarkRule rule : {LandmarkRule::Intersect, LandmarkRule::Restrict})
    for (const LandmarkEmpty empty : {LandmarkEmpty::Fallback, LandmarkEmpty::Room, LandmarkEmpty::Unknown}) {
      const Localizer localizer(map, {.top_n = 1, .landmark_rule = rule, .landmark_empty = empty});
      const LandmarkStudyResult study = learn_landmarks(localizer, queries);
      std::uniform_int_distribution<std::size_t> pick(0, study.labels.size() - 1);
      int differs = 0;
      for (int trial = 0; trial < 4; ++trial) {
        const std::size_t removed = pick(random);
        std::vector<std::string> others = study.labels;
        others.erase(others.begin() + static_cast<std::ptrdiff_t>(removed));
        const LandmarkTest filtered = test_landmarks(localizer, queries, others);
        SCOPED_TRACE(fmt::format("{} {} without {}", landmark_rule_name(rule), landmark_empty_name(empty),
                                 study.labels[removed]));
        EXPECT_NEAR(filtered.error_landmarks_m, study.error_without_m[removed], 1e-9);
        EXPECT_NEAR(filtered.error_all_labels_m, study.baseline_error_m, 1e-9);
        differs += study.error_without_m[removed] != study.baseline_error_m;
      }
      std::printf("[agreement] %s, %s: %d of 4 removals change the error\n", std::string(landmark_rule_name(rule)).c_str(),
                  std::string(landmark_empty_name(empty)).c_str(), differs);
    }
}

// The default landmark pipeline (leave-one-out, 0.1 m, intersect, fallback), learned on the first
// half of the queries and judged on the second, on sensor seeds other than the demo's (11): the
// paper's claim is that it lowers the error with a non-trivial landmark set (at least 5 labels, at
// most 10% of the descriptors left empty). As docs/guide.md says (and why), the default pipeline never
// meets that bar here, and greedy elimination with restrict meets it on 3 of the 5 seeds.
constexpr std::string_view kScheme = "test-sensor-seed:";  // + the sensor seed

TEST(SyntheticClaims, HeldOutLandmarksAcrossSensorSeeds) {
  register_scene_encoder_scheme(std::string(kScheme), [](const std::string& model) -> std::unique_ptr<SceneEncoder> {
    return make_simulated_scene_encoder(kSyntheticModel, {.seed = std::stoull(model.substr(kScheme.size()))});
  });
  test::TempDir dir;
  const SyntheticSequences sequences = write_synthetic_world(dir.path());
  const Sequence queries = read_sequence(sequences.query, {.require_image_files = false});
  int holds = 0, restrict_greedy_holds = 0;
  for (const int seed : {1, 2, 3, 4, 5}) {
    const std::filesystem::path file = dir / fmt::format("map{}.sqlite", seed);
    build_map(sequences.reference, file, {.model = fmt::format("{}{}", kScheme, seed), .labels = sequences.labels});
    const Map map = Map::open(file);
    for (const LandmarkRule rule : {LandmarkRule::Intersect, LandmarkRule::Restrict})
      for (const LandmarkSearch search : {LandmarkSearch::LeaveOneOut, LandmarkSearch::Greedy}) {
        const Localizer localizer(map, {.landmark_rule = rule});
        const LandmarkStudyResult study = learn_landmarks(localizer, queries, {.search = search, .holdout = 0.5});
        const LandmarkTest& t = *study.held_out;
        const double empty = 100.0 * (t.emptied_queries + t.emptied_references) / (t.queries + t.references);
        const bool met = t.error_landmarks_m <= t.error_all_labels_m && study.landmarks.size() >= 5 && empty <= 10;
        std::printf("[held-out] seed %d, %s, %s: %zu landmarks, %.1f%% empty, %.2f m with every label, %.2f m with "
                    "the landmarks: %s\n",
                    seed, std::string(landmark_rule_name(rule)).c_str(), std::string(landmark_search_name(search)).c_str(),
                    study.landmarks.size(), empty, t.error_all_labels_m, t.error_landmarks_m, met ? "met" : "not met");
        if (rule == LandmarkRule::Intersect && search == LandmarkSearch::LeaveOneOut) holds += met;
        if (rule == LandmarkRule::Restrict && search == LandmarkSearch::Greedy) restrict_greedy_holds += met;
        // Each greedy step lowers the learning error, so its landmarks never do worse there.
        if (search == LandmarkSearch::Greedy)
          EXPECT_LE(study.learning.error_landmarks_m, study.learning.error_all_labels_m);
        EXPECT_EQ(t.queries, 50);
      }
  }
  std::printf("[held-out] the default pipeline meets the bar on %d of 5 seeds, restrict + greedy on %d\n", holds,
              restrict_greedy_holds);
  EXPECT_EQ(holds, 0);
  EXPECT_EQ(restrict_greedy_holds, 3);
}

}  // namespace
}  // namespace fmloc
