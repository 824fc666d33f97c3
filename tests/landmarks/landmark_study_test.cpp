#include "landmarks/landmark_study.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "localize/map_matcher.hpp"

namespace fmloc {
namespace {

constexpr float kClipScale = 100.0f;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct StudyInput {
  RoomTable rooms;
  std::vector<StudyFrame> references, queries;
  StudySettings settings;
};

// Cosines on a grid of 0.01, so that equal logits occur: tied scores in a top-k, frames whose top
// label is theirs alone and frames that share it, and (with every fifth reference a copy of an
// earlier one elsewhere) references that tie for a query. Room embeddings in 3-d with θ = 0.5 give
// room terms between 0 and 1.
StudyInput random_input(unsigned seed, int references, int queries, int labels, int k) {
  std::mt19937 random(seed);
  StudyInput input;
  std::normal_distribution<float> component;
  for (int room = 0; room < 4; ++room)
    input.rooms.add("room " + std::to_string(room), {component(random), component(random), component(random)});
  std::uniform_int_distribution<int> step(15, 35), room(-1, 3), coordinate(0, 20);
  const auto random_frame = [&] {
    StudyFrame frame;
    for (int l = 0; l < labels; ++l) frame.cosines.push_back(0.01f * step(random));
    frame.room = room(random);
    for (double& value : frame.position) value = coordinate(random);
    return frame;
  };
  for (int r = 0; r < references; ++r) {
    input.references.push_back(random_frame());
    if (r % 5 == 4) {
      const StudyFrame& earlier = input.references[std::uniform_int_distribution<int>(0, r - 1)(random)];
      input.references.back().cosines = earlier.cosines;
      input.references.back().room = earlier.room;
    }
  }
  for (int q = 0; q < queries; ++q) input.queries.push_back(random_frame());
  input.settings = {kClipScale, k, 0.5};
  return input;
}

// How many frames have a top cosine that no other label of theirs has.
int frames_with_a_sole_top(const std::vector<StudyFrame>& frames) {
  int count = 0;
  for (const StudyFrame& frame : frames) {
    const float top = *std::ranges::max_element(frame.cosines);
    count += std::ranges::count(frame.cosines, top) == 1;
  }
  return count;
}

// Equal, NaN (every query unknown) equal to NaN.
void expect_identical(const StudyError& fast, const StudyError& naive) {
  if (std::isnan(naive.mean_error_m)) EXPECT_TRUE(std::isnan(fast.mean_error_m));
  else EXPECT_EQ(fast.mean_error_m, naive.mean_error_m);
  EXPECT_EQ(fast.unknown, naive.unknown);
  EXPECT_EQ(fast.emptied_queries, naive.emptied_queries);
  EXPECT_EQ(fast.emptied_references, naive.emptied_references);
}

void expect_identical(const LandmarkStudy& fast, const LandmarkStudy& naive) {
  expect_identical(fast.baseline, naive.baseline);
  ASSERT_EQ(fast.without.size(), naive.without.size());
  for (std::size_t l = 0; l < naive.without.size(); ++l) {
    SCOPED_TRACE(l);
    expect_identical(fast.without[l], naive.without[l]);
  }
}

std::vector<double> errors_without(const LandmarkStudy& study) {
  std::vector<double> errors;
  for (const StudyError& e : study.without) errors.push_back(e.mean_error_m);
  return errors;
}

constexpr LandmarkRule kRules[] = {LandmarkRule::Intersect, LandmarkRule::Restrict};
constexpr LandmarkEmpty kEmpties[] = {LandmarkEmpty::Fallback, LandmarkEmpty::Room, LandmarkEmpty::Unknown};

std::string error_of(const auto& call) {
  try {
    call();
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

TEST(LandmarkStudy, FastEqualsNaiveOnRandomInputs) {
  for (const LandmarkRule rule : kRules)
    for (const LandmarkEmpty empty : kEmpties) {
      int changed = 0;
      for (const unsigned seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
        const int k = 1 + static_cast<int>(seed % 5);
        StudyInput input = random_input(seed, 40, 15, 12, k);
        input.settings.rule = rule;
        input.settings.empty = empty;
        ASSERT_GT(frames_with_a_sole_top(input.references), 0);
        ASSERT_LT(frames_with_a_sole_top(input.references), 40);
        const LandmarkStudy naive = landmark_study_naive(input.references, input.queries, input.rooms, input.settings);
        ASSERT_EQ(naive.without.size(), 12u);
        SCOPED_TRACE(fmt::format("{} {} seed {}", landmark_rule_name(rule), landmark_empty_name(empty), seed));
        expect_identical(landmark_study(input.references, input.queries, input.rooms, input.settings, 1), naive);
        expect_identical(landmark_study(input.references, input.queries, input.rooms, input.settings, 3), naive);
        expect_identical(landmark_study(input.references, input.queries, input.rooms, input.settings), naive);
        for (const StudyError& error : naive.without)
          changed += !(error.mean_error_m == naive.baseline.mean_error_m);
      }
      EXPECT_GT(changed, 10) << landmark_rule_name(rule) << " " << landmark_empty_name(empty);  // removals change matches
    }
}

TEST(LandmarkStudy, StudyErrorOfASetEqualsTheStudysRemovalOfOneLabel) {
  for (const LandmarkRule rule : kRules) {
    StudyInput input = random_input(11, 30, 12, 8, 3);
    input.settings.rule = rule;
    input.settings.empty = LandmarkEmpty::Room;
    const LandmarkStudy study = landmark_study(input.references, input.queries, input.rooms, input.settings);
    for (int removed = 0; removed < 8; ++removed) {
      std::vector<int> labels;
      for (int l = 0; l < 8; ++l)
        if (l != removed) labels.push_back(l);
      SCOPED_TRACE(removed);
      expect_identical(study_error(input.references, input.queries, input.rooms, input.settings, labels),
                       study.without[removed]);
    }
  }
}

TEST(LandmarkStudy, GreedyFastEqualsNaiveOnRandomInputs) {
  for (const LandmarkRule rule : kRules)
    for (const unsigned seed : {21u, 22u, 23u}) {
      StudyInput input = random_input(seed, 30, 12, 8, 2 + static_cast<int>(seed % 3));
      input.settings.rule = rule;
      const Elimination naive =
          greedy_elimination_naive(input.references, input.queries, input.rooms, input.settings, 0.0);
      const Elimination fast = greedy_elimination(input.references, input.queries, input.rooms, input.settings, 0.0);
      SCOPED_TRACE(fmt::format("{} seed {}", landmark_rule_name(rule), seed));
      EXPECT_EQ(fast.kept, naive.kept);
      ASSERT_EQ(fast.steps.size(), naive.steps.size());
      for (std::size_t s = 0; s < naive.steps.size(); ++s) {
        EXPECT_EQ(fast.steps[s].removed, naive.steps[s].removed);
        expect_identical(fast.steps[s].error, naive.steps[s].error);
        // Each step lowers the error.
        EXPECT_LT(naive.steps[s].error.mean_error_m,
                  s == 0 ? naive.baseline.mean_error_m : naive.steps[s - 1].error.mean_error_m);
      }
    }
}

TEST(LandmarkStudy, FastEqualsNaiveWhereDifferentCosinesRoundToOneScore) {
  // At logit scale 1, cosines a few float steps apart give terms so close that many scores are the
  // same float, and top_k_active orders those by label, not by term.
  StudyInput input = random_input(8, 40, 15, 12, 3);
  std::mt19937 random(8);
  for (auto* frames : {&input.references, &input.queries})
    for (StudyFrame& frame : *frames)
      for (float& cosine : frame.cosines)
        for (int step = static_cast<int>(random() % 4); step > 0; --step) cosine = std::nextafter(cosine, 1.0f);
  input.settings.logit_scale_exp = 1;
  expect_identical(landmark_study(input.references, input.queries, input.rooms, input.settings),
                   landmark_study_naive(input.references, input.queries, input.rooms, input.settings));
}

TEST(LandmarkStudy, FastEqualsNaiveForAKBeyondTheLabelsAndWithoutRoomTerms) {
  StudyInput input = random_input(7, 30, 10, 6, 20);
  expect_identical(landmark_study(input.references, input.queries, input.rooms, input.settings),
                   landmark_study_naive(input.references, input.queries, input.rooms, input.settings));
  input.settings.theta = 1;  // the room term off: many totals of 0 tie
  input.settings.k = 2;
  expect_identical(landmark_study(input.references, input.queries, input.rooms, input.settings),
                   landmark_study_naive(input.references, input.queries, input.rooms, input.settings));
}

// Three references and two queries over four labels, k = 1 and no rooms: each query matches the
// reference that shares its top label. Label 3 is what ties query 1 to reference 1; without it
// query 1's top label is 1, which it shares with reference 2 at the same score.
TEST(LandmarkStudy, RemovingALandmarkSendsAQueryToAFarReference) {
  const std::vector<StudyFrame> references{{{0.30f, 0.20f, 0.20f, 0.20f}, -1, {0, 0, 0}},
                                           {{0.20f, 0.25f, 0.20f, 0.30f}, -1, {10, 0, 0}},
                                           {{0.20f, 0.30f, 0.20f, 0.20f}, -1, {0, 10, 0}}};
  const std::vector<StudyFrame> queries{{{0.30f, 0.20f, 0.20f, 0.20f}, -1, {0, 1, 0}},
                                        {{0.20f, 0.30f, 0.20f, 0.35f}, -1, {10, 0, 2}}};
  const RoomTable rooms;
  const StudySettings settings{kClipScale, 1, kDefaultRoomThreshold, LandmarkRule::Restrict};
  const LandmarkStudy study = landmark_study(references, queries, rooms, settings);
  EXPECT_DOUBLE_EQ(study.baseline.mean_error_m, 1.5);  // distances 1 and 2
  const double without_3 = (1 + std::sqrt(204.0)) / 2;
  EXPECT_EQ(study.without.size(), 4u);
  EXPECT_DOUBLE_EQ(study.without[0].mean_error_m, 1.5);
  EXPECT_DOUBLE_EQ(study.without[1].mean_error_m, 1.5);
  EXPECT_DOUBLE_EQ(study.without[2].mean_error_m, 1.5);
  EXPECT_DOUBLE_EQ(study.without[3].mean_error_m, without_3);
  expect_identical(study, landmark_study_naive(references, queries, rooms, settings));

  EXPECT_EQ(select_landmarks(study), std::vector<int>{3});
  EXPECT_EQ(select_landmarks(study, without_3 - 1.5 - 0.01), std::vector<int>{3});
  EXPECT_TRUE(select_landmarks(study, without_3 - 1.5 + 0.01).empty());
}

// k = 5 over ten labels, restrict: the query's sixth label (5) is the only one it shares with the
// reference beside it, so removing its top label brings 5 into its descriptor and the match moves
// there.
struct SixthLabelCase {
  std::vector<StudyFrame> references, queries;
  StudySettings settings{kClipScale, 5, kDefaultRoomThreshold, LandmarkRule::Restrict};
};
SixthLabelCase sixth_label_case() {
  std::vector<float> far(10, 0.15f), near(10, 0.15f), query(10, 0.15f);
  far[0] = 0.30f;
  for (int l = 6; l < 10; ++l) far[l] = 0.28f;
  near[5] = 0.30f;
  for (int l = 6; l < 10; ++l) near[l] = 0.20f;
  for (int l = 0; l < 6; ++l) query[l] = 0.30f - 0.01f * l;
  return {{{far, -1, {0, 0, 0}}, {near, -1, {20, 0, 0}}}, {{query, -1, {20, 1, 0}}}};
}

TEST(LandmarkStudy, RemovingALabelBringsTheSixthIntoTheDescriptor) {
  const auto [references, queries, settings] = sixth_label_case();
  const RoomTable rooms;
  const LandmarkStudy study = landmark_study(references, queries, rooms, settings);
  EXPECT_DOUBLE_EQ(study.baseline.mean_error_m, std::sqrt(401.0));  // label 0 ties it to the far reference
  EXPECT_DOUBLE_EQ(study.without[0].mean_error_m, 1.0);
  expect_identical(study, landmark_study_naive(references, queries, rooms, settings));
  EXPECT_TRUE(select_landmarks(study).empty());  // label 0 misleads: removing it helps
}

TEST(LandmarkStudy, ScoresThatRoundToOneFloatRankByLabel) {
  // The query's label 1 has the larger cosine by one float step, but at logit scale 1 both scores
  // round to 0.5, so its top label is 0, which only the far reference has.
  const float cosine = 0.3f;
  const std::vector<StudyFrame> references{{{0.9f, 0.1f}, -1, {0, 0, 0}}, {{0.1f, 0.9f}, -1, {1, 0, 0}}};
  const std::vector<StudyFrame> queries{{{cosine, std::nextafter(cosine, 1.0f)}, -1, {1, 0, 0}}};
  const RoomTable rooms;
  const StudySettings settings{1.0f, 1, kDefaultRoomThreshold, LandmarkRule::Restrict};
  ASSERT_EQ(top_k_active(queries[0].cosines, std::vector<int>{0, 1}, 1.0f, 1).front().label, 0);
  const LandmarkStudy study = landmark_study(references, queries, rooms, settings);
  EXPECT_EQ(study.baseline.mean_error_m, 1.0);
  expect_identical(study, landmark_study_naive(references, queries, rooms, settings));
}

TEST(LandmarkStudy, RemovingATopLabelFarAboveTheRestRenormalisesAnew) {
  // At logit scale 1000 the other labels' terms against the top logit are 0 in double; once the
  // top label is gone the softmax must start again from the new largest logit.
  const std::vector<StudyFrame> references{{{0.9f, -0.8f, -0.9f}, -1, {0, 0, 0}},
                                           {{-0.9f, 0.9f, -0.8f}, -1, {5, 0, 0}}};
  const std::vector<StudyFrame> queries{{{-0.8f, -0.9f, 0.9f}, -1, {0, 1, 0}},
                                        {{0.9f, -0.8f, -0.9f}, -1, {4, 0, 0}}};
  const RoomTable rooms;
  const StudySettings settings{1000.0f, 1, kDefaultRoomThreshold, LandmarkRule::Restrict};
  const LandmarkStudy study = landmark_study(references, queries, rooms, settings);
  expect_identical(study, landmark_study_naive(references, queries, rooms, settings));
  // Query 0 shares no top label and goes to reference 0 (1 m), query 1 shares label 0 with it (4 m).
  EXPECT_DOUBLE_EQ(study.baseline.mean_error_m, 2.5);
  // Without label 1, both query 0 and reference 1 top label 2.
  EXPECT_EQ(errors_without(study), (std::vector<double>{2.5, (std::sqrt(26.0) + 4) / 2, 2.5}));
}

TEST(LandmarkStudy, TheRoomTermCanDecideTheMatch) {
  RoomTable rooms;
  rooms.add("office", {1, 0});
  rooms.add("kitchen", {0, 1});
  // Both references share the query's top label at the same score; only the room tells them apart.
  const std::vector<float> cosines{0.30f, 0.20f};
  const std::vector<StudyFrame> references{{cosines, 0, {0, 0, 0}}, {cosines, 1, {3, 4, 0}}};
  const std::vector<StudyFrame> queries{{cosines, 1, {3, 4, 0}}};
  const LandmarkStudy study = landmark_study(references, queries, rooms, {kClipScale, 1, 0.75});
  EXPECT_EQ(study.baseline.mean_error_m, 0.0);
  EXPECT_EQ(errors_without(study), (std::vector<double>{0.0, 0.0}));
  // Without the room term the two tie, and the lower reference wins.
  const LandmarkStudy no_rooms = landmark_study(references, queries, rooms, {kClipScale, 1, 1.0});
  EXPECT_EQ(no_rooms.baseline.mean_error_m, 5.0);
  expect_identical(no_rooms, landmark_study_naive(references, queries, rooms, {kClipScale, 1, 1.0}));
}

TEST(LandmarkStudy, SelectionKeepsTheLabelsThatGainAtLeastTheThreshold) {
  LandmarkStudy study{{.mean_error_m = 2.0}, {}};
  for (const double error : {2.0625, 2.125, 2.5, 1.0, 2.0}) study.without.push_back({.mean_error_m = error});
  EXPECT_EQ(select_landmarks(study), (std::vector<int>{1, 2}));
  EXPECT_EQ(select_landmarks(study, 0.125), (std::vector<int>{1, 2}));  // a gain equal to the threshold counts
  EXPECT_EQ(select_landmarks(study, 0.0), (std::vector<int>{0, 1, 2, 4}));
  EXPECT_TRUE(select_landmarks(study, 1.0).empty());
  EXPECT_THROW(select_landmarks(study, kNaN), Error);
}

// Cosines 0.30, 0.28, 0.26, 0.10 at logit scale 100: softmax terms 1, e^-2, e^-4, e^-20 against the
// largest; k = 2.
const std::vector<float> kFilterCosines{0.30f, 0.28f, 0.26f, 0.10f};

TEST(LandmarkFilter, IntersectKeepsTheLandmarksOfTheTopKWithTheirScores) {
  const std::vector<ObjectScore> top = top_k(label_scores(kFilterCosines, kClipScale), 2);
  const double sum = 1 + std::exp(-2.0) + std::exp(-4.0) + std::exp(-20.0);
  ASSERT_EQ(top.size(), 2u);
  EXPECT_NEAR(top[1].score, std::exp(-2.0) / sum, 1e-6);
  const std::vector<ObjectScore> kept =
      landmark_objects(kFilterCosines, top, std::vector<int>{1, 2, 3}, LandmarkRule::Intersect, kClipScale, 2);
  EXPECT_EQ(kept, (std::vector<ObjectScore>{top[1]}));  // label 2 does not move up
  EXPECT_TRUE(landmark_objects(kFilterCosines, top, std::vector<int>{3}, LandmarkRule::Intersect, kClipScale, 2).empty());
}

TEST(LandmarkFilter, RestrictRenormalizesOverTheLandmarks) {
  const std::vector<ObjectScore> top = top_k(label_scores(kFilterCosines, kClipScale), 2);
  const std::vector<ObjectScore> kept =
      landmark_objects(kFilterCosines, top, std::vector<int>{1, 2, 3}, LandmarkRule::Restrict, kClipScale, 2);
  const double sum = 1 + std::exp(-2.0) + std::exp(-18.0);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].label, 1);
  EXPECT_NEAR(kept[0].score, 1 / sum, 1e-6);
  EXPECT_EQ(kept[1].label, 2);
  EXPECT_NEAR(kept[1].score, std::exp(-2.0) / sum, 1e-6);
  const std::vector<ObjectScore> alone =
      landmark_objects(kFilterCosines, top, std::vector<int>{3}, LandmarkRule::Restrict, kClipScale, 2);
  EXPECT_EQ(alone, (std::vector<ObjectScore>{{3, 1.0f}}));
}

TEST(LandmarkFilter, EachChoiceForAnEmptyDescriptor) {
  const FrameDescription frame{{}, kFilterCosines, "", {}};
  MatchOptions options;
  options.top_k = 2;
  const std::vector<ObjectScore> top = top_k(label_scores(kFilterCosines, kClipScale), 2);
  EXPECT_EQ(filtered_objects(frame, kClipScale, options).matched, top);  // no landmarks: no filter
  EXPECT_FALSE(filtered_objects(frame, kClipScale, options).emptied);
  options.landmarks = std::vector<int>{3};
  for (const LandmarkEmpty empty : kEmpties) {
    options.landmark_empty = empty;
    const FilteredObjects filtered = filtered_objects(frame, kClipScale, options);
    SCOPED_TRACE(landmark_empty_name(empty));
    EXPECT_TRUE(filtered.emptied);
    EXPECT_TRUE(filtered.objects.empty());
    EXPECT_EQ(filtered.matched, empty == LandmarkEmpty::Fallback ? top : std::vector<ObjectScore>{});
  }
  options.landmark_rule = LandmarkRule::Restrict;  // restrict never leaves a descriptor empty
  EXPECT_FALSE(filtered_objects(frame, kClipScale, options).emptied);
  EXPECT_EQ(filtered_objects(frame, kClipScale, options).matched, (std::vector<ObjectScore>{{3, 1.0f}}));
}

TEST(LandmarkFilter, RuleAndEmptyNamesRoundTrip) {
  for (const LandmarkRule rule : kRules) EXPECT_EQ(parse_landmark_rule(landmark_rule_name(rule)), rule);
  for (const LandmarkEmpty empty : kEmpties) EXPECT_EQ(parse_landmark_empty(landmark_empty_name(empty)), empty);
  EXPECT_EQ(error_of([] { parse_landmark_rule("refill"); }), "'refill' is not a landmark rule (intersect or restrict)");
  EXPECT_NE(error_of([] { parse_landmark_empty(""); }), "");
}

// k = 1, no rooms. Reference 0 at x = 0 tops label 0, reference 1 at x = 10 tops label 1, and so
// does the query at x = 9. Removing label 1 leaves the query and reference 1 without an object
// under intersect; under restrict, over {0, 2}, reference 1 tops label 2 and the query label 0.
TEST(LandmarkStudy, RemovingALabelUnderEachRuleAndEmptyChoice) {
  const std::vector<StudyFrame> references{{{0.30f, 0.20f, 0.20f}, -1, {0, 0, 0}},
                                           {{0.20f, 0.30f, 0.25f}, -1, {10, 0, 0}}};
  const std::vector<StudyFrame> queries{{{0.20f, 0.30f, 0.19f}, -1, {9, 0, 0}}};
  const RoomTable rooms;
  const auto study = [&](LandmarkRule rule, LandmarkEmpty empty) {
    const StudySettings settings{kClipScale, 1, kDefaultRoomThreshold, rule, empty};
    const LandmarkStudy fast = landmark_study(references, queries, rooms, settings);
    expect_identical(fast, landmark_study_naive(references, queries, rooms, settings));
    EXPECT_EQ(fast.baseline.mean_error_m, 1.0);
    return fast.without[1];
  };
  // Intersect, fallback: both descriptors fall back to label 1, the match stays.
  StudyError e = study(LandmarkRule::Intersect, LandmarkEmpty::Fallback);
  EXPECT_EQ(e.mean_error_m, 1.0);
  EXPECT_EQ(e.emptied_queries, 1);
  EXPECT_EQ(e.emptied_references, 1);
  // Intersect, room: the empty query scores 0 everywhere; the lower reference wins the tie.
  e = study(LandmarkRule::Intersect, LandmarkEmpty::Room);
  EXPECT_EQ(e.mean_error_m, 9.0);
  EXPECT_EQ(e.unknown, 0);
  // Intersect, unknown: the query is not localized.
  e = study(LandmarkRule::Intersect, LandmarkEmpty::Unknown);
  EXPECT_TRUE(std::isnan(e.mean_error_m));
  EXPECT_EQ(e.unknown, 1);
  EXPECT_EQ(e.emptied_queries, 1);
  // Restrict: the query tops label 0 (0.20 > 0.19), which only reference 0 has.
  e = study(LandmarkRule::Restrict, LandmarkEmpty::Fallback);
  EXPECT_EQ(e.mean_error_m, 9.0);
  EXPECT_EQ(e.emptied_queries, 0);
  EXPECT_EQ(e.emptied_references, 0);
}

TEST(LandmarkStudy, TheExclusionRadiusKeepsAQueryFromItsNeighbours) {
  // The query is a copy of reference 0; reference 1 beside it looks the same, reference 2 differs.
  const std::vector<float> same{0.30f, 0.20f}, other{0.20f, 0.30f};
  const std::vector<StudyFrame> references{{same, -1, {0, 0, 0}}, {same, -1, {1, 0, 0}}, {other, -1, {5, 0, 0}}};
  const std::vector<StudyFrame> queries{references[0]};
  const RoomTable rooms;
  StudySettings settings{kClipScale, 1, kDefaultRoomThreshold};
  EXPECT_EQ(landmark_study(references, queries, rooms, settings).baseline.mean_error_m, 0.0);
  settings.exclude_radius_m = 0.5;  // itself excluded: its neighbour
  EXPECT_EQ(landmark_study(references, queries, rooms, settings).baseline.mean_error_m, 1.0);
  settings.exclude_radius_m = 2;
  const LandmarkStudy study = landmark_study(references, queries, rooms, settings);
  EXPECT_EQ(study.baseline.mean_error_m, 5.0);
  expect_identical(study, landmark_study_naive(references, queries, rooms, settings));
  settings.exclude_radius_m = 6;
  EXPECT_EQ(error_of([&] { landmark_study(references, queries, rooms, settings); }),
            "landmark study: query 0 has no reference farther than 6 m from it");
}

// The sixth-label case: removing label 0 lowers the error from sqrt(401) to 1 m.
TEST(LandmarkStudy, GreedyRemovesTheLabelThatLowersTheErrorMost) {
  const auto [references, queries, settings] = sixth_label_case();
  const RoomTable rooms;
  const Elimination search = greedy_elimination(references, queries, rooms, settings, 0.1);
  ASSERT_FALSE(search.steps.empty());
  EXPECT_EQ(search.steps.front().removed, 0);
  EXPECT_DOUBLE_EQ(search.steps.front().error.mean_error_m, 1.0);
  EXPECT_EQ(search.steps.size(), 1u);  // nothing lowers 1 m by 0.1 m more
  EXPECT_EQ(search.kept, (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_TRUE(greedy_elimination(references, queries, rooms, settings, 100).steps.empty());
  EXPECT_NE(error_of([&] { greedy_elimination(references, queries, rooms, settings, -1); }), "");
}

TEST(LandmarkStudy, ATopKScoreThatIsZeroInFloatIsAnError) {
  // Logits 90 and -90: the second label's score, e^-180, is 0 in float, and k = 5 keeps it.
  const std::vector<StudyFrame> frames{{{0.9f, -0.9f}, -1, {0, 0, 0}}};
  const RoomTable rooms;
  const StudySettings settings{kClipScale, 5, kDefaultRoomThreshold};
  EXPECT_THROW(landmark_study(frames, frames, rooms, settings), Error);
  EXPECT_THROW(landmark_study_naive(frames, frames, rooms, settings), Error);
}

TEST(LandmarkStudy, BadInputsAreErrorsThatNameTheProblem) {
  RoomTable rooms;
  rooms.add("office", {1, 0});
  const StudyFrame frame{{0.2f, 0.3f, 0.25f}, 0, {0, 0, 0}};
  const std::vector<StudyFrame> frames{frame, frame};
  const StudySettings settings{kClipScale, 2, kDefaultRoomThreshold};
  const auto both = [&](std::vector<StudyFrame> references, std::vector<StudyFrame> queries, StudySettings s) {
    const std::string fast = error_of([&] { landmark_study(references, queries, rooms, s); });
    EXPECT_EQ(error_of([&] { landmark_study_naive(references, queries, rooms, s); }), fast);
    return fast;
  };
  EXPECT_EQ(both({}, frames, settings), "landmark study: there are no reference frames");
  EXPECT_EQ(both(frames, {}, settings), "landmark study: there are no query frames");

  StudyFrame short_frame = frame;
  short_frame.cosines.pop_back();
  EXPECT_EQ(both(frames, {frame, short_frame}, settings), "landmark study: query 1 has 2 label cosines, reference 0 has 3");
  EXPECT_EQ(both({frame, short_frame}, frames, settings),
            "landmark study: reference 1 has 2 label cosines, reference 0 has 3");

  StudyFrame bad = frame;
  bad.cosines[1] = static_cast<float>(kNaN);
  EXPECT_EQ(both(frames, {bad}, settings), "landmark study: query 0: the cosine of label 1 is not finite");
  bad = frame;
  bad.room = 1;
  EXPECT_EQ(both({bad}, frames, settings), "landmark study: reference 0: room 1 is not in the room table of 1 rooms");
  bad.room = -2;
  EXPECT_NE(both({bad}, frames, settings), "");
  bad = frame;
  bad.position[2] = kNaN;
  EXPECT_EQ(both(frames, {bad}, settings), "landmark study: query 0: the position is not finite");

  EXPECT_NE(both(frames, frames, {0.0f, 2, 0.75}), "");
  EXPECT_NE(both(frames, frames, {kClipScale, -1, 0.75}), "");
  EXPECT_NE(both(frames, frames, {kClipScale, 2, kNaN}), "");
  EXPECT_NE(error_of([&] { landmark_study(frames, frames, rooms, settings, -1); }), "");
  EXPECT_EQ(error_of([&] { landmark_study(frames, frames, rooms, settings); }), "");
}

}  // namespace
}  // namespace fmloc
