// One query against a map of 100,000 references, single-threaded: ReferenceIndex::top_n against
// the brute-force loop it reproduces bit for bit.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "match/matcher.hpp"

namespace fmloc {
namespace {

constexpr int kReferences = 100'000;
constexpr int kLabels = 100;
constexpr int kRooms = 20;
constexpr int kRoomDimension = 512;  // the size of the benchmark's random room embeddings
constexpr int kQueries = 64;         // cycled through, so that no single query decides the time
constexpr int kTopN = 5;
constexpr float kClipScale = 100.0f;

struct BenchMap {
  RoomTable rooms;
  std::vector<Descriptor> references, queries;
};

// A CLIP-like descriptor: random cosines around 0.2 for every label, their softmax's top 5, and a
// random room.
Descriptor random_descriptor(std::mt19937& random) {
  std::normal_distribution<float> cosine(0.2f, 0.03f);
  std::vector<float> cosines(kLabels);
  for (float& c : cosines) c = cosine(random);
  return {top_k(label_scores(cosines, kClipScale), 5), std::uniform_int_distribution<int>(0, kRooms - 1)(random)};
}

const BenchMap& bench_map() {
  static const BenchMap map = [] {
    BenchMap map;
    std::mt19937 random(2023);
    std::normal_distribution<float> component;
    for (int room = 0; room < kRooms; ++room) {
      std::vector<float> embedding(kRoomDimension);
      for (float& value : embedding) value = component(random);
      map.rooms.add("room " + std::to_string(room), std::move(embedding));
    }
    for (int r = 0; r < kReferences; ++r) map.references.push_back(random_descriptor(random));
    for (int q = 0; q < kQueries; ++q) map.queries.push_back(random_descriptor(random));
    return map;
  }();
  return map;
}

void BM_TopN_Index(benchmark::State& state) {
  const BenchMap& map = bench_map();
  const ReferenceIndex index(map.references, map.rooms);
  int q = 0;
  for (auto _ : state) benchmark::DoNotOptimize(index.top_n(map.queries[q++ % kQueries], map.rooms, kTopN));
}
BENCHMARK(BM_TopN_Index)->Unit(benchmark::kMicrosecond);

void BM_TopN_BruteForce(benchmark::State& state) {
  const BenchMap& map = bench_map();
  int q = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(
        top_n_brute_force(map.references, map.queries[q++ % kQueries], map.rooms, kDefaultRoomThreshold, kTopN));
}
BENCHMARK(BM_TopN_BruteForce)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace fmloc
