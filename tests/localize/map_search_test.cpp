// Ranking frames and rooms by a text's scores (localize/map_search.hpp), on hand-made embeddings
// whose answers are known.
#include "localize/map_search.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "descriptor/scene_encoder.hpp"

namespace fmloc {
namespace {

// Unit rows in 3-D: frame f's image embedding leans toward axis 0 by angle_deg[f].
Matrix images(const std::vector<double>& angle_deg) {
  Matrix m(static_cast<int>(angle_deg.size()), 3);
  for (int f = 0; f < m.rows; ++f) {
    const double a = angle_deg[static_cast<std::size_t>(f)] * M_PI / 180;
    m.row(f)[0] = static_cast<float>(std::cos(a));
    m.row(f)[1] = static_cast<float>(std::sin(a));
  }
  return m;
}

std::vector<float> scores_for_axis0(const Matrix& image_embeddings) {
  Matrix text(1, 3);
  text.row(0)[0] = 1;
  const Matrix c = cosines(image_embeddings, text);
  return c.data;
}

TEST(MapSearch, FramesRankByCosineBestFirst) {
  // cos 60°, 10°, 80°, 30°, 10°: frames 1 and 4 tie (map order), then 3, 0, 2.
  const std::vector<float> scores = scores_for_axis0(images({60, 10, 80, 30, 10}));
  const std::vector<ScoredFrame> top = rank_frames(scores, 4);
  ASSERT_EQ(top.size(), 4u);
  EXPECT_EQ(top[0].frame, 1);
  EXPECT_EQ(top[1].frame, 4);
  EXPECT_EQ(top[2].frame, 3);
  EXPECT_EQ(top[3].frame, 0);
  EXPECT_NEAR(top[0].score, std::cos(10 * M_PI / 180), 1e-6);
  EXPECT_NEAR(top[3].score, 0.5, 1e-6);
  EXPECT_EQ(rank_frames(scores, 10).size(), 5u);  // no more than the map has
}

TEST(MapSearch, RoomsRankByTheMeanOfTheirBestFrames) {
  // The kitchen has one frame that looks straight at the text (0°) and otherwise poor views; the
  // office three good ones (20°). Its best frame alone ranks the kitchen first; the mean of the best
  // three ranks the office first; a room's best frames come best first.
  const std::vector<float> scores = scores_for_axis0(images({0, 85, 85, 20, 20, 20, 70}));
  const std::vector<std::string> rooms = {"kitchen", "kitchen", "kitchen", "office", "office", "office", ""};
  const std::vector<ScoredRoom> by_best = rank_rooms(scores, rooms, 1, 5);
  ASSERT_EQ(by_best.size(), 2u);  // the frame without a room counts for none
  EXPECT_EQ(by_best[0].room, "kitchen");
  EXPECT_NEAR(by_best[0].score, 1.0, 1e-6);
  ASSERT_EQ(by_best[0].best.size(), 1u);
  EXPECT_EQ(by_best[0].best[0].frame, 0);

  const std::vector<ScoredRoom> by_three = rank_rooms(scores, rooms, 3, 5);
  ASSERT_EQ(by_three.size(), 2u);
  EXPECT_EQ(by_three[0].room, "office");
  EXPECT_NEAR(by_three[0].score, std::cos(20 * M_PI / 180), 1e-6);
  EXPECT_EQ(by_three[1].room, "kitchen");
  EXPECT_NEAR(by_three[1].score, (1 + 2 * std::cos(85 * M_PI / 180)) / 3, 1e-6);
  ASSERT_EQ(by_three[1].best.size(), 3u);
  EXPECT_EQ(by_three[1].best[0].frame, 0);

  // A room with fewer frames than best_k: the mean of those it has.
  const std::vector<ScoredRoom> by_ten = rank_rooms(scores, rooms, 10, 1);
  ASSERT_EQ(by_ten.size(), 1u);
  EXPECT_EQ(by_ten[0].room, "office");
  EXPECT_EQ(by_ten[0].best.size(), 3u);
}

TEST(MapSearch, FusedRanksAreTheMeanPercentiles) {
  const std::vector<float> a = {0.3f, 0.1f, 0.2f, 0.2f};  // percentiles 1, 1/4, 3/4, 3/4 (tie)
  const std::vector<float> b = {0.0f, 0.9f, 0.5f, 0.1f};  // 1/4, 1, 3/4, 2/4
  const std::vector<float> fused = fused_ranks(a, b);
  ASSERT_EQ(fused.size(), 4u);
  EXPECT_FLOAT_EQ(fused[0], (1.0f + 0.25f) / 2);
  EXPECT_FLOAT_EQ(fused[1], (0.25f + 1.0f) / 2);
  EXPECT_FLOAT_EQ(fused[2], (0.75f + 0.75f) / 2);
  EXPECT_FLOAT_EQ(fused[3], (0.75f + 0.5f) / 2);
}

}  // namespace
}  // namespace fmloc
