// Sequence filtering (fmloc localize --filter hmm) against a map of 100,000 references, one thread:
// per frame the semantic emission scoring (the reference index's kFilterCandidates best, with their
// S_sem) and the forward update; and the transition precompute. The references lie along a
// robot's path (a random walk, 0.5 m per frame, in a 500 m square, rooms of 10 m x 10 m cells);
// their descriptors are random, so the belief spreads over as many states as the filter keeps,
// its worst case.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "filter/sequence_filter.hpp"
#include "filter/transitions.hpp"
#include "match/matcher.hpp"
#include "random_descriptors.hpp"

namespace fmloc {
namespace {

constexpr int kReferences = 100'000;
constexpr int kQueries = 64;  // cycled through
constexpr double kSide = 500, kStep = 0.5, kRoomCell = 10;

struct BenchMap {
  RoomTable rooms;
  std::vector<Descriptor> references, queries;
  std::vector<ReferencePlace> places;
};

const BenchMap& bench_map() {
  static const BenchMap map = [] {
    BenchMap map;
    std::mt19937 random(2024);
    map.rooms = bench::random_rooms(random);
    std::normal_distribution<double> turn(0, 0.3);
    double x = kSide / 2, y = kSide / 2, heading = 0;
    for (int r = 0; r < kReferences; ++r) {
      map.references.push_back(bench::random_descriptor(random));
      heading += turn(random);
      x += kStep * std::cos(heading);
      y += kStep * std::sin(heading);
      if (x < 0 || x > kSide || y < 0 || y > kSide) {  // turn back at the square's edge
        heading += std::numbers::pi;
        x = std::clamp(x, 0.0, kSide);
        y = std::clamp(y, 0.0, kSide);
      }
      const std::string room = std::to_string(int(x / kRoomCell)) + "," + std::to_string(int(y / kRoomCell));
      map.places.push_back({std::array<double, 3>{x, y, 1.2}, room});
    }
    for (int q = 0; q < kQueries; ++q) map.queries.push_back(bench::random_descriptor(random));
    return map;
  }();
  return map;
}

void BM_TransitionPrecompute(benchmark::State& state) {
  const BenchMap& map = bench_map();
  std::size_t transitions = 0;
  for (auto _ : state) transitions = TransitionGraph::of_places(map.places, 1.0).transitions();
  state.counters["transitions"] = double(transitions);
}
BENCHMARK(BM_TransitionPrecompute)->Unit(benchmark::kMillisecond)->Iterations(1);

// One frame: the candidates' S_sem from the reference index, then the forward update.
void BM_FilterFrame(benchmark::State& state) {
  const BenchMap& map = bench_map();
  const ReferenceIndex index(map.references, map.rooms);
  const TransitionGraph graph = TransitionGraph::of_places(map.places, 1.0);
  ForwardFilter filter(graph, {.temperature = emission_temperature(MatchMode::Semantic)});
  int q = 0;
  std::vector<RankedReference> candidates;
  std::size_t listed = 0;
  for (auto _ : state) {
    candidates.clear();
    for (const Match& m : index.top_n(map.queries[q++ % kQueries], map.rooms, kFilterCandidates))
      candidates.push_back({m.reference, m.score.total, m.score});
    listed = filter.update(candidates).listed.size();
    benchmark::DoNotOptimize(listed);
  }
  state.counters["listed_states"] = double(listed);
}
BENCHMARK(BM_FilterFrame)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fmloc
