#include "descriptor/descriptor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

constexpr float kClipScale = 100.0f;  // exp(logit_scale) of openai's CLIP models
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The softmax written out the obvious way, in double.
std::vector<double> softmax(const std::vector<float>& cosines, double scale) {
  std::vector<double> e;
  double sum = 0;
  for (const float c : cosines) sum += e.emplace_back(std::exp(scale * c));
  for (double& v : e) v /= sum;
  return e;
}

TEST(Descriptor, LabelScoresAreTheSoftmaxOfTheScaledCosines) {
  const std::vector<float> cosines{0.20f, 0.30f, 0.25f, 0.21f};
  const std::vector<float> scores = label_scores(cosines, kClipScale);
  const std::vector<double> expected = softmax(cosines, kClipScale);
  ASSERT_EQ(scores.size(), cosines.size());
  double sum = 0;
  for (std::size_t l = 0; l < scores.size(); ++l) {
    EXPECT_FLOAT_EQ(scores[l], expected[l]) << l;
    EXPECT_GT(scores[l], 0.0f) << l;
    sum += scores[l];
  }
  EXPECT_NEAR(sum, 1.0, 1e-6);
  EXPECT_TRUE(label_scores({}, kClipScale).empty());
}

TEST(Descriptor, LabelScoresStayFiniteWhereTheNaiveExponentialOverflows) {
  // Logits 896 and 912: exp overflows even a double; the shifted softmax gives 1 / (1 + e^-16) and
  // its complement.
  const std::vector<float> scores = label_scores(std::vector<float>{0.875f, 0.890625f}, 1024.0f);
  const double e = std::exp(-16.0);
  EXPECT_FLOAT_EQ(scores[0], e / (1 + e));
  EXPECT_FLOAT_EQ(scores[1], 1 / (1 + e));
}

TEST(Descriptor, LabelScoresRejectABadScaleOrCosine) {
  const std::vector<float> cosines{0.2f, 0.3f};
  EXPECT_THROW(label_scores(cosines, 0.0f), Error);
  EXPECT_THROW(label_scores(cosines, -100.0f), Error);
  EXPECT_THROW(label_scores(cosines, kNaN), Error);
  EXPECT_THROW(label_scores(std::vector<float>{0.2f, kNaN}, kClipScale), Error);
}

TEST(Descriptor, TopKOrdersByScoreAndTiesByLabel) {
  const std::vector<float> scores{0.1f, 0.4f, 0.2f, 0.4f, 0.3f};
  EXPECT_EQ(top_k(scores, 3), (std::vector<ObjectScore>{{1, 0.4f}, {3, 0.4f}, {4, 0.3f}}));
  EXPECT_EQ(top_k(scores, 10), (std::vector<ObjectScore>{{1, 0.4f}, {3, 0.4f}, {4, 0.3f}, {2, 0.2f}, {0, 0.1f}}));
  EXPECT_TRUE(top_k(scores, 0).empty());
  const std::vector<float> all_equal(9, 0.25f);
  EXPECT_EQ(top_k(all_equal, 4), (std::vector<ObjectScore>{{0, 0.25f}, {1, 0.25f}, {2, 0.25f}, {3, 0.25f}}));
}

TEST(Descriptor, TopKRejectsANegativeKOrAScoreThatIsNotFinite) {
  EXPECT_THROW(top_k(std::vector<float>{0.5f}, -1), Error);
  EXPECT_THROW(top_k(std::vector<float>{0.5f, kNaN}, 1), Error);
}

TEST(Descriptor, TopKActiveOverAllLabelsIsTopKOfTheLabelScores) {
  const std::vector<float> cosines{0.21f, 0.25f, 0.19f, 0.27f, 0.25f, 0.30f, 0.22f};
  const std::vector<int> all{0, 1, 2, 3, 4, 5, 6};
  EXPECT_EQ(top_k_active(cosines, all, kClipScale, 5), top_k(label_scores(cosines, kClipScale), 5));
  EXPECT_EQ(top_k_active(cosines, all, kClipScale, 50), top_k(label_scores(cosines, kClipScale), 50));
}

TEST(Descriptor, RemovingOneOfTheTopFiveMovesTheSixthUpAndRenormalises) {
  // Ranked by cosine: 5, 3, 1, 4 (tie with 1, so after it), 6, then 0 sixth.
  const std::vector<float> cosines{0.21f, 0.25f, 0.19f, 0.27f, 0.25f, 0.30f, 0.22f};
  const std::vector<ObjectScore> full = top_k(label_scores(cosines, kClipScale), 5);
  ASSERT_EQ(full.size(), 5u);
  EXPECT_EQ((std::vector<int>{full[0].label, full[1].label, full[2].label, full[3].label, full[4].label}),
            (std::vector<int>{5, 3, 1, 4, 6}));

  const std::vector<int> without_3{0, 1, 2, 4, 5, 6};
  const std::vector<ObjectScore> reduced = top_k_active(cosines, without_3, kClipScale, 5);
  std::vector<float> gathered;
  for (const int l : without_3) gathered.push_back(cosines[l]);
  const std::vector<float> reduced_scores = label_scores(gathered, kClipScale);
  // Original label ids, with the scores of the softmax over the six active labels, bit for bit.
  EXPECT_EQ(reduced, (std::vector<ObjectScore>{{5, reduced_scores[4]},
                                               {1, reduced_scores[1]},
                                               {4, reduced_scores[3]},
                                               {6, reduced_scores[5]},
                                               {0, reduced_scores[0]}}));
  EXPECT_GT(reduced[0].score, full[0].score);  // the sum shrank, so every remaining score grew
}

TEST(Descriptor, SoftmaxPartsReproduceTopKActive) {
  const std::vector<float> cosines{0.21f, 0.25f, 0.19f, 0.27f, 0.25f, 0.30f, 0.22f};
  const std::vector<int> active{0, 1, 2, 4, 6};
  double max_logit = -std::numeric_limits<double>::infinity();
  for (const int l : active) max_logit = std::max(max_logit, softmax_logit(cosines[l], kClipScale));
  double sum = 0;
  for (const int l : active) sum += softmax_term(cosines[l], kClipScale, max_logit);
  std::vector<ObjectScore> expected;
  for (const int l : active) expected.push_back({l, softmax_score(softmax_term(cosines[l], kClipScale, max_logit), sum)});
  std::ranges::sort(expected, ranks_before);
  EXPECT_EQ(top_k_active(cosines, active, kClipScale, 5), expected);  // bit for bit
  EXPECT_EQ(expected[0].label, 1);  // labels 1 and 4 tie on the top score: the lower first
  EXPECT_EQ(expected[1].label, 4);

  EXPECT_TRUE(ranks_before({3, 0.5f}, {0, 0.25f}));
  EXPECT_TRUE(ranks_before({0, 0.5f}, {1, 0.5f}));
  EXPECT_FALSE(ranks_before({1, 0.5f}, {0, 0.5f}));
}

TEST(Descriptor, TopKActiveRejectsLabelsOutsideTheListOrOutOfOrder) {
  const std::vector<float> cosines{0.2f, 0.3f, 0.25f};
  EXPECT_THROW(top_k_active(cosines, std::vector<int>{0, 3}, kClipScale, 2), Error);
  EXPECT_THROW(top_k_active(cosines, std::vector<int>{-1, 1}, kClipScale, 2), Error);
  EXPECT_THROW(top_k_active(cosines, std::vector<int>{2, 1}, kClipScale, 2), Error);
  EXPECT_THROW(top_k_active(cosines, std::vector<int>{1, 1}, kClipScale, 2), Error);
  EXPECT_THROW(top_k_active(cosines, std::vector<int>{0, 1}, kClipScale, -1), Error);
  EXPECT_TRUE(top_k_active(cosines, {}, kClipScale, 5).empty());
}

TEST(Descriptor, RoomTableNormalisesAndDedupesByLabel) {
  RoomTable rooms;
  EXPECT_EQ(rooms.add("kitchen", {3, 4}), 0);
  EXPECT_EQ(rooms.add("hallway", {0, 2}), 1);
  EXPECT_EQ(rooms.add("kitchen", {1, 0}), 0);  // known label: the first embedding stays
  EXPECT_EQ(rooms.size(), 2);
  EXPECT_EQ(rooms.labels, (std::vector<std::string>{"kitchen", "hallway"}));
  EXPECT_FLOAT_EQ(rooms.embeddings[0][0], 0.6f);
  EXPECT_FLOAT_EQ(rooms.embeddings[0][1], 0.8f);
  EXPECT_EQ(rooms.embeddings[1], (std::vector<float>{0, 1}));
}

TEST(Descriptor, RoomTableRejectsEmbeddingsThatCannotBeUnitVectors) {
  RoomTable rooms;
  rooms.add("office", {1, 0});
  EXPECT_THROW(rooms.add("kitchen", {}), Error);
  EXPECT_THROW(rooms.add("kitchen", {1, 0, 0}), Error);
  EXPECT_THROW(rooms.add("kitchen", {0, 0}), Error);
  EXPECT_THROW(rooms.add("kitchen", {kNaN, 1}), Error);
  EXPECT_EQ(rooms.size(), 1);
}

TEST(Descriptor, ProblemsNameWhatIsWrong) {
  EXPECT_EQ(descriptor_problem({{{3, 0.5f}, {1, 0.25f}}, 1}, 2), "");
  EXPECT_EQ(descriptor_problem({{}, -1}, 0), "");
  EXPECT_EQ(descriptor_problem({{{3, 0.5f}, {3, 0.25f}}, -1}, 0), "object label 3 appears twice");
  EXPECT_EQ(descriptor_problem({{{-2, 0.5f}}, -1}, 0), "object label -2 is negative");
  EXPECT_NE(descriptor_problem({{{2, 0.0f}}, -1}, 0), "");
  EXPECT_NE(descriptor_problem({{{2, kNaN}}, -1}, 0), "");
  EXPECT_EQ(descriptor_problem({{}, 2}, 2), "room 2 is not in the room table of 2 rooms");
  EXPECT_NE(descriptor_problem({{}, -2}, 2), "");
}

}  // namespace
}  // namespace fmloc
