#include "match/matcher.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

// Expects the same references with bit-identical scores, rank by rank.
void expect_identical(const std::vector<Match>& actual, const std::vector<Match>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t i = 0; i < actual.size(); ++i) {
    EXPECT_EQ(actual[i].reference, expected[i].reference) << "rank " << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(actual[i].score.total), std::bit_cast<std::uint64_t>(expected[i].score.total))
        << "rank " << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(actual[i].score.object), std::bit_cast<std::uint64_t>(expected[i].score.object))
        << "rank " << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(actual[i].score.room), std::bit_cast<std::uint64_t>(expected[i].score.room))
        << "rank " << i;
  }
}

// Six rooms whose embeddings give every kind of dot product: above 0.75 (0.8, 0.9, 0.96, 0.98),
// below, and two labels with one embedding (equal room terms).
RoomTable six_rooms() {
  RoomTable rooms;
  rooms.add("hallway", {1, 0, 0, 0});
  rooms.add("corridor", {0.9f, 0.43589f, 0, 0});
  rooms.add("entrance", {0.8f, 0.6f, 0, 0});
  rooms.add("kitchen", {0, 0, 1, 0});
  rooms.add("pantry", {0, 0, 0.96f, 0.28f});
  rooms.add("hall", {1, 0, 0, 0});
  return rooms;
}

// Random descriptors with up to five of `label_count` labels and scores from a few values, so that
// totals tie often; rooms from the first room_count rooms or none.
class DescriptorGenerator {
 public:
  DescriptorGenerator(unsigned seed, int label_count, int room_count)
      : random_(seed), labels_(label_count), room_count_(room_count) {
    for (int l = 0; l < label_count; ++l) labels_[l] = l;
  }

  Descriptor operator()() {
    static constexpr float kScores[] = {0.125f, 0.25f, 0.5f, 0.75f, 0.3f};
    std::ranges::shuffle(labels_, random_);
    Descriptor d;
    const int k = std::uniform_int_distribution<int>(0, 5)(random_);
    for (int i = 0; i < k; ++i) d.objects.push_back({labels_[i], kScores[random_() % std::size(kScores)]});
    d.room = room_count_ == 0 ? -1 : std::uniform_int_distribution<int>(-1, room_count_ - 1)(random_);
    return d;
  }

  std::mt19937& random() { return random_; }

 private:
  std::mt19937 random_;
  std::vector<int> labels_;
  int room_count_;
};

TEST(Matcher, IndexEqualsBruteForceOnRandomMaps) {
  int tied_neighbours = 0, unshared_in_results = 0;
  for (unsigned seed = 0; seed < 200; ++seed) {
    for (const bool with_rooms : {false, true}) {
      RoomTable rooms = with_rooms ? six_rooms() : RoomTable{};
      DescriptorGenerator reference_generator(seed, 12, rooms.size());
      std::vector<Descriptor> references(std::uniform_int_distribution<int>(0, 300)(reference_generator.random()));
      std::ranges::generate(references, std::ref(reference_generator));
      const ReferenceIndex index075(references, rooms, 0.75);
      const ReferenceIndex index1(references, rooms, 1.0);
      // Queries may use a room the table gained after indexing, and labels no reference has.
      if (with_rooms) rooms.add("lobby", {0.1f, 0, 0.9f, 0});
      DescriptorGenerator query_generator(seed + 1000, 15, rooms.size());
      for (int q = 0; q < 3; ++q) {
        const Descriptor query = query_generator();
        for (const auto& [index, theta] : {std::pair{&index075, 0.75}, std::pair{&index1, 1.0}})
          for (const int n : {1, 5, 50}) {
            SCOPED_TRACE("seed " + std::to_string(seed) + " rooms " + std::to_string(with_rooms) + " query " +
                         std::to_string(q) + " theta " + std::to_string(theta) + " n " + std::to_string(n));
            const std::vector<Match> expected = top_n_brute_force(references, query, rooms, theta, n);
            expect_identical(index->top_n(query, rooms, n), expected);
            for (std::size_t i = 1; i < expected.size(); ++i)
              tied_neighbours += expected[i].score.total == expected[i - 1].score.total;
            for (const Match& m : expected) unshared_in_results += m.score.object == 0;
          }
      }
    }
  }
  // The maps exercised what the index shortcuts: ties, and references that share no label.
  EXPECT_GT(tied_neighbours, 1000);
  EXPECT_GT(unshared_in_results, 1000);
}

TEST(Matcher, EqualTotalsRankInReferenceOrder) {
  RoomTable rooms;
  const int office = rooms.add("office", {1, 0});
  const std::vector<Descriptor> references{
      {{{5, 0.5f}}, office},  // shares no label, but its room scores 1
      {{{1, 0.5f}}, -1},
      {{{1, 0.5f}}, -1},
      {{{5, 0.5f}}, office},
      {{{7, 0.5f}}, -1},
  };
  const ReferenceIndex index(references, rooms);
  const std::vector<Match> matches = index.top_n({{{1, 0.5f}}, office}, rooms, 5);
  ASSERT_EQ(matches.size(), 5u);
  std::vector<int> order;
  for (const Match& m : matches) order.push_back(m.reference);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(matches[0].score.total, 1.0);
  EXPECT_EQ(matches[0].score.room, 1.0);
  EXPECT_EQ(matches[1].score.object, 1.0);
  EXPECT_EQ(matches[4].score.total, 0.0);
}

TEST(Matcher, QueryBelowTheMinimumScoreIsUnknown) {
  const RoomTable rooms;
  const std::vector<Descriptor> references{{{{1, 0.5f}}, -1}, {{{1, 0.25f}, {2, 0.5f}}, -1}, {{{3, 0.5f}}, -1}};
  const ReferenceIndex index(references, rooms);
  const Descriptor query{{{1, 0.5f}, {2, 0.5f}}, -1};  // totals 1, 1.5, 0
  EXPECT_EQ(index.top_n(query, rooms, 3).size(), 3u);
  EXPECT_EQ(index.top_n(query, rooms, 3, 1.5).size(), 3u);  // the best is not below 1.5
  EXPECT_TRUE(index.top_n(query, rooms, 3, 1.6).empty());
  EXPECT_TRUE(top_n_brute_force(references, query, rooms, 0.75, 3, 1.6).empty());
  const std::vector<Match> best = index.top_n(query, rooms, 1, 1.0);
  ASSERT_EQ(best.size(), 1u);
  EXPECT_EQ(best[0].reference, 1);
  EXPECT_EQ(best[0].score.total, 1.5);
}

TEST(Matcher, NBeyondTheMapGivesEveryReference) {
  const RoomTable rooms;
  const std::vector<Descriptor> references{{{{1, 0.5f}}, -1}, {{{2, 0.5f}}, -1}};
  const ReferenceIndex index(references, rooms);
  EXPECT_EQ(index.top_n({{{2, 0.5f}}, -1}, rooms, 50).size(), 2u);
  EXPECT_TRUE(index.top_n({{{2, 0.5f}}, -1}, rooms, 0).empty());
  EXPECT_TRUE(ReferenceIndex({}, rooms).top_n({{{2, 0.5f}}, -1}, rooms, 5).empty());
}

TEST(Matcher, QueryRoomsMayComeFromAnotherTable) {
  RoomTable map_rooms = six_rooms();
  RoomTable query_rooms;
  query_rooms.add("garage", {0, 1, 0, 0});
  const int corridor = query_rooms.add("corridor", map_rooms.embeddings[1]);
  DescriptorGenerator generator(7, 12, map_rooms.size());
  std::vector<Descriptor> references(100);
  std::ranges::generate(references, std::ref(generator));
  const ReferenceIndex index(references, map_rooms);
  Descriptor query = generator();
  query.room = corridor;
  const std::vector<Match> matches = index.top_n(query, query_rooms, 10);
  query.room = 1;
  expect_identical(matches, top_n_brute_force(references, query, map_rooms, kDefaultRoomThreshold, 10));
  EXPECT_GT(matches[0].score.room, 0.0);
}

TEST(Matcher, InvalidInputIsAnError) {
  const RoomTable rooms = six_rooms();
  const std::vector<Descriptor> valid{{{{1, 0.5f}}, 0}};
  EXPECT_THROW(ReferenceIndex(std::vector<Descriptor>{{{{1, 0.5f}}, 0}, {{{1, 0.5f}, {1, 0.25f}}, 0}}, rooms), Error);
  EXPECT_THROW(ReferenceIndex(std::vector<Descriptor>{{{{1, 0.5f}}, 6}}, rooms), Error);
  EXPECT_THROW(ReferenceIndex(std::vector<Descriptor>{{{{1, 0.0f}}, 0}}, rooms), Error);
  EXPECT_THROW(ReferenceIndex(valid, rooms, std::numeric_limits<double>::quiet_NaN()), Error);
  const ReferenceIndex index(valid, rooms);
  EXPECT_THROW(index.top_n({{{1, 0.5f}}, 0}, rooms, -1), Error);
  EXPECT_THROW(index.top_n({{{1, 0.5f}}, 6}, rooms, 1), Error);
  EXPECT_THROW(index.top_n({{{1, 0.5f}}, 0}, RoomTable{}, 1), Error);
  EXPECT_THROW(top_n_brute_force(std::vector<Descriptor>{{{{1, 0.5f}}, 9}}, valid[0], rooms, 0.75, 1), Error);
  try {
    ReferenceIndex(std::vector<Descriptor>{{{{1, 0.5f}}, 0}, {{{2, 0.5f}, {2, 0.25f}}, 0}}, rooms);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "matcher: reference 1: object label 2 appears twice");
  }
}

}  // namespace
}  // namespace fmloc
