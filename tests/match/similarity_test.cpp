#include "match/similarity.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

// Scores that are exact in binary, so that the expected sums are exact too.
const Descriptor kQuery{{{1, 0.5f}, {2, 0.25f}, {3, 0.125f}}, -1};
const Descriptor kReference{{{4, 0.375f}, {2, 0.5f}, {3, 0.125f}}, -1};

TEST(Similarity, ObjectTermAddsMinOverMaxForTheSharedLabelsOnly) {
  // Labels 2 and 3 are shared: 0.25 / 0.5 + 0.125 / 0.125; labels 1 and 4 count nothing.
  EXPECT_EQ(object_similarity(kQuery.objects, kReference.objects), 1.5);
  EXPECT_EQ(object_similarity(kReference.objects, kQuery.objects), 1.5);
  EXPECT_EQ(object_similarity(kQuery.objects, kQuery.objects), 3.0);
  EXPECT_EQ(object_similarity(kQuery.objects, std::vector<ObjectScore>{{7, 0.5f}, {8, 0.5f}}), 0.0);
  EXPECT_EQ(object_similarity(kQuery.objects, {}), 0.0);
}

TEST(Similarity, ScoreRatioIsMinOverMax) {
  EXPECT_EQ(score_ratio(0.25f, 0.75f), 1.0 / 3.0);
  EXPECT_EQ(score_ratio(0.75f, 0.25f), 1.0 / 3.0);
  EXPECT_EQ(score_ratio(0.4f, 0.4f), 1.0);
}

TEST(Similarity, RoomTermRescalesDotProductsAboveTheThreshold) {
  const std::vector<float> office{1, 0};
  const std::vector<float> near{0.875f, 0.5f};  // not unit: the dot product with office is exactly 0.875
  EXPECT_EQ(room_similarity(office, near, 0.75), 0.5);   // (0.875 - 0.75) / 0.25
  EXPECT_EQ(room_similarity(office, near, 0.5), 0.75);   // (0.875 - 0.5) / 0.5
  EXPECT_EQ(room_similarity(office, near, 0.875), 0.0);  // only x > θ counts
  EXPECT_EQ(room_similarity(office, near, 0.9), 0.0);
  EXPECT_EQ(room_similarity(office, office, 0.75), 1.0);
  EXPECT_EQ(room_similarity(office, std::vector<float>{-1, 0}, -1.5), 0.2);  // (-1 + 1.5) / 2.5
}

TEST(Similarity, ThresholdOfOneOrMoreTurnsTheRoomTermOff) {
  const std::vector<float> office{1, 0};
  const std::vector<float> longer{2, 0};  // x = 2 would pass any θ below 2
  EXPECT_EQ(room_similarity(office, office, 1.0), 0.0);
  EXPECT_EQ(room_similarity(office, longer, 1.0), 0.0);
  EXPECT_EQ(room_similarity(office, longer, 1.5), 0.0);
}

TEST(Similarity, RoomEmbeddingsOfDifferentSizesAreAnError) {
  EXPECT_THROW(room_similarity(std::vector<float>{1, 0}, std::vector<float>{1, 0, 0}, 0.75), Error);
}

TEST(Similarity, TotalIsObjectPlusRoom) {
  RoomTable rooms;
  const int conference = rooms.add("conference room", {1, 0});
  const int meeting = rooms.add("meeting room", {0.96f, 0.28f});  // unit: dot with conference is 0.96
  Descriptor query = kQuery, reference = kReference;
  query.room = conference;
  reference.room = meeting;
  const Similarity s = semantic_similarity(query, reference, rooms, kDefaultRoomThreshold);
  EXPECT_EQ(s.object, 1.5);
  EXPECT_NEAR(s.room, 0.84, 1e-6);  // (0.96 - 0.75) / 0.25
  EXPECT_EQ(s.total, s.object + s.room);

  reference.room = conference;
  EXPECT_EQ(semantic_similarity(query, reference, rooms, kDefaultRoomThreshold).room, 1.0);
  const Similarity off = semantic_similarity(query, reference, rooms, 1.0);
  EXPECT_EQ(off.room, 0.0);
  EXPECT_EQ(off.total, 1.5);
}

TEST(Similarity, AMissingRoomScoresNothing) {
  RoomTable rooms;
  const int kitchen = rooms.add("kitchen", {0, 1});
  for (const auto& [query_room, reference_room] : {std::pair{-1, kitchen}, std::pair{kitchen, -1}, std::pair{-1, -1}}) {
    Descriptor query = kQuery, reference = kReference;
    query.room = query_room;
    reference.room = reference_room;
    const Similarity s = semantic_similarity(query, reference, rooms, kDefaultRoomThreshold);
    EXPECT_EQ(s.room, 0.0);
    EXPECT_EQ(s.total, 1.5);
  }
}

}  // namespace
}  // namespace fmloc
