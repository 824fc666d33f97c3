// One query against a map of 100,000 references, single-threaded: ReferenceIndex::top_n against
// the brute-force loop it reproduces bit for bit.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "match/matcher.hpp"
#include "random_descriptors.hpp"

namespace fmloc {
namespace {

constexpr int kReferences = 100'000;
constexpr int kQueries = 64;         // cycled through, so that no single query decides the time
constexpr int kTopN = 5;

struct BenchMap {
  RoomTable rooms;
  std::vector<Descriptor> references, queries;
};

const BenchMap& bench_map() {
  static const BenchMap map = [] {
    BenchMap map;
    std::mt19937 random(2023);
    map.rooms = bench::random_rooms(random);
    for (int r = 0; r < kReferences; ++r) map.references.push_back(bench::random_descriptor(random));
    for (int q = 0; q < kQueries; ++q) map.queries.push_back(bench::random_descriptor(random));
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
