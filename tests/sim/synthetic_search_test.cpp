// Searching the synthetic office floor in words (Map::search, Localizer::search), judged by the
// world itself: which room holds each landmark, and which frames see each object (the sensor
// without noise). Prints the measurements docs/guide.md reports for the room aggregate and the
// label scores.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <thread>

#include "fmloc/fmloc.hpp"
#include "sim/synthetic.hpp"
#include "sim/synthetic_world.hpp"
#include "sim/vision_language_sensor.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

struct Floor {
  SyntheticWorld world = SyntheticWorld::office_floor();
  test::TempDir dir;
  std::optional<Localizer> localizer;

  Floor() {
    const SyntheticSequences sequences = write_synthetic_world(dir.path());
    build_map(sequences.reference, dir / "map.sqlite", {.model = kSyntheticModel, .labels = sequences.labels});
    localizer.emplace(Map::open(dir / "map.sqlite"));
  }

  // The landmarks of each room, the labels the floor's rooms are built from (its unique static
  // objects), that some reference frame sees: a map cannot know where what no image shows is (the
  // hallway's mirror, which the tour passes with its back to it).
  std::map<std::string, std::vector<std::string>> landmarks() const {
    const auto seen = seen_by();
    std::map<std::string, std::vector<std::string>> out;
    for (const WorldObject& o : world.objects())
      if (o.kind == ObjectKind::StaticUnique && seen.contains(o.label))
        out[world.room_at(o.position[0], o.position[1])].push_back(o.label);
    return out;
  }
  // Per object label on the floor, the reference frames that see it (the sensor without noise).
  std::map<std::string, std::set<std::string>> seen_by() const {
    const SimulatedVisionLanguageSensor sensor(world, {.noise_sigma = 0});
    std::map<std::string, std::set<std::string>> out;
    for (const SimFrame& f : world.reference_run()) {
      const std::vector<float> c = sensor.cosines(f, false);
      for (const WorldObject& o : world.objects()) {
        const auto l = static_cast<std::size_t>(std::ranges::find(world.labels(), o.label) - world.labels().begin());
        if (c[l] > SensorOptions{}.base_cosine + 1e-6) out[o.label].insert(f.name);
      }
    }
    return out;
  }
};

const Floor& floor_map() {
  static const Floor f;
  return f;
}

struct RoomsFound {
  int first = 0;        // landmarks that rank their own room first
  double margin = 0;    // the mean lead of the first room's score over the second's, where it is theirs
};

RoomsFound rooms_found(const Floor& floor, const SearchOptions& options) {
  RoomsFound out;
  int landmarks = 0;
  for (const auto& [room, labels] : floor.landmarks()) {
    for (const SearchResult& r : floor.localizer->search(labels, options)) {
      ++landmarks;
      if (r.rooms.size() < 2 || r.rooms[0].room != room) continue;
      ++out.first;
      out.margin += r.rooms[0].score - r.rooms[1].score;
    }
  }
  out.margin /= landmarks;
  return out;
}

// Of each on-floor label's top 10 frames, the share that see it; the mean over the labels.
double frame_precision(const Floor& floor, const SearchOptions& options) {
  const auto seen = floor.seen_by();
  std::vector<std::string> labels;
  for (const auto& [label, frames] : seen) labels.push_back(label);
  double sum = 0;
  for (const SearchResult& r : floor.localizer->search(labels, options)) {
    int hits = 0;
    for (const FrameHit& f : r.frames) hits += seen.at(r.text).contains(f.name);
    sum += hits / static_cast<double>(r.frames.size());
  }
  return sum / static_cast<double>(labels.size());
}

TEST(SyntheticSearch, EachLandmarkRanksItsRoomFirstInEveryRoom) {
  const Floor& floor = floor_map();
  ASSERT_EQ(floor.landmarks().size(), floor.world.rooms().size());  // every room has landmarks
  for (const auto& [room, labels] : floor.landmarks()) {
    const std::vector<SearchResult> results = floor.localizer->search(labels, {.by = SearchBy::Room});
    ASSERT_EQ(results.size(), labels.size());
    for (const SearchResult& r : results) {
      ASSERT_FALSE(r.rooms.empty()) << r.text;
      EXPECT_EQ(r.rooms[0].room, room) << r.text;
      EXPECT_EQ(r.rooms[0].frames.size(), 3u);
      ASSERT_TRUE(r.rooms[0].centroid);
      const Room& box = *std::ranges::find(floor.world.rooms(), room, &Room::name);
      EXPECT_TRUE(box.contains((*r.rooms[0].centroid)[0], (*r.rooms[0].centroid)[1])) << room;
    }
  }
}

TEST(SyntheticSearch, FramesAreTheOnesThatSeeTheObject) {
  const Floor& floor = floor_map();
  const std::vector<std::string> text = {"coffee machine"};
  const std::set<std::string> seen = floor.seen_by().at("coffee machine");
  ASSERT_EQ(seen.size(), 4u);  // four frames of the tour see it, all in the kitchen
  const std::vector<SearchResult> results = floor.localizer->search(text, {.top = 4});
  ASSERT_EQ(results.size(), 1u);
  ASSERT_EQ(results[0].frames.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(seen.contains(results[0].frames[i].name)) << results[0].frames[i].name;
    EXPECT_EQ(results[0].frames[i].room, "kitchen");
    ASSERT_TRUE(results[0].frames[i].pose);
    if (i > 0) {
      EXPECT_LE(results[0].frames[i].score, results[0].frames[i - 1].score);
    }
  }
  // Map::search loads the model for the call and gives the same.
  const Map map = Map::open(floor.dir / "map.sqlite");
  EXPECT_EQ(search_json(map.search(text, {.top = 4})), search_json(results));
}

TEST(SyntheticSearch, SeveralThreadsSearchOneLocalizerBesideLocalizing) {
  const Floor& floor = floor_map();
  const std::vector<std::string> texts = {"whiteboard", "sink", "kitchen"};
  const std::string expected = search_json(floor.localizer->search(texts, {.by = SearchBy::Room}));
  std::vector<std::string> got(4);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < got.size(); ++t)
    threads.emplace_back([&, t] {
      if (t == 0) floor.localizer->localize(ImageInput("ref_0001.png"));
      got[t] = search_json(floor.localizer->search(texts, {.by = SearchBy::Room}));
    });
  for (std::thread& t : threads) t.join();
  for (const std::string& g : got) EXPECT_EQ(g, expected);
}

TEST(SyntheticSearch, OptionsOutOfRangeNameTheField) {
  const Floor& floor = floor_map();
  const std::vector<std::string> text = {"sink"};
  EXPECT_EQ(test::error_of([&] { floor.localizer->search(text, {.top = 0}); }),
            "SearchOptions::top must be at least 1, not 0");
  EXPECT_EQ(test::error_of([&] { floor.localizer->search(text, {.room_frames = 0}); }),
            "SearchOptions::room_frames must be at least 1, not 0");
  EXPECT_NE(test::error_of([&] { floor.localizer->search(text, {.prompt = "no placeholder"}); })
                .find("SearchOptions::prompt: "),
            std::string::npos);
}

// The measurements behind SearchOptions' defaults: the room aggregate (the mean of the best K
// frames, K = 1 being the best frame alone and K = 200 every frame's mean) and the label scores.
TEST(SyntheticSearch, DefaultsRankAtLeastAsWellAsTheAlternatives) {
  const Floor& floor = floor_map();
  int landmarks = 0;
  for (const auto& [room, labels] : floor.landmarks()) landmarks += static_cast<int>(labels.size());
  std::map<int, RoomsFound> by_k;
  for (const int k : {1, 2, 3, 5, 10, 200}) {
    by_k[k] = rooms_found(floor, {.top = 2, .by = SearchBy::Room, .room_frames = k});
    std::printf("room aggregate: mean of the best %3d frames: %d of %d landmarks rank their room first, mean lead %.4f\n",
                k, by_k[k].first, landmarks, by_k[k].margin);
  }
  const RoomsFound fused_rooms =
      rooms_found(floor, {.top = 2, .by = SearchBy::Room, .label_scores = SearchLabelScores::Fused});
  const double cosine_precision = frame_precision(floor, {.top = 10});
  const double fused_precision = frame_precision(floor, {.top = 10, .label_scores = SearchLabelScores::Fused});
  std::printf("label scores: cosine: %d of %d rooms first, frame precision@10 %.3f; fused: %d, precision@10 %.3f\n",
              by_k[3].first, landmarks, cosine_precision, fused_rooms.first, fused_precision);
  const RoomsFound chosen = by_k[SearchOptions{}.room_frames];
  EXPECT_EQ(chosen.first, landmarks);
  for (const auto& [k, found] : by_k) {
    EXPECT_GE(chosen.first, found.first) << k;
    EXPECT_GE(chosen.margin, by_k[200].margin);  // the mean over all frames blurs the room that sees it
  }
  EXPECT_GE(cosine_precision, fused_precision);
  EXPECT_GE(chosen.first, fused_rooms.first);
}

}  // namespace
}  // namespace fmloc
