// Sequence filtering (fmloc localize --filter hmm) against maps of 100,000 and 1,000,000
// references: the transition precompute (on OpenMP's threads) and parsing the graph a map keeps;
// on one thread, per frame the forward update alone, the
// semantic emission scoring (the reference index's kFilterCandidates best, with their S_sem) and
// the forward update together, and the smoother. The references lie along a robot's path (a random
// walk, 0.5 m per frame, in a 500 m square, rooms of 10 m x 10 m cells) over floors of 100,000
// references each, 4 m apart; their descriptors are random, so the belief spreads over as many
// states as the filter keeps, its worst case.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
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

constexpr int kFloorReferences = 100'000;
constexpr int kQueries = 64;  // cycled through
constexpr double kSide = 500, kStep = 0.5, kRoomCell = 10, kFloorHeight = 4;

struct BenchMap {
  RoomTable rooms;
  std::vector<Descriptor> references, queries;
  std::vector<ReferencePlace> places;
  std::unique_ptr<ReferenceIndex> index;
  std::unique_ptr<TransitionGraph> graph;  // motion 1 m
  std::vector<std::vector<RankedReference>> candidates;  // per query: the index's best, with S_sem
};

BenchMap make_map(int references) {
  BenchMap map;
  std::mt19937 random(2024);
  map.rooms = bench::random_rooms(random);
  std::normal_distribution<double> turn(0, 0.3);
  double x = kSide / 2, y = kSide / 2, heading = 0;
  for (int r = 0; r < references; ++r) {
    const int floor = r / kFloorReferences;  // the stairs are where the walk is when a floor is done
    map.references.push_back(bench::random_descriptor(random));
    heading += turn(random);
    x += kStep * std::cos(heading);
    y += kStep * std::sin(heading);
    if (x < 0 || x > kSide || y < 0 || y > kSide) {  // turn back at the square's edge
      heading += std::numbers::pi;
      x = std::clamp(x, 0.0, kSide);
      y = std::clamp(y, 0.0, kSide);
    }
    const std::string room = std::to_string(floor) + ":" + std::to_string(int(x / kRoomCell)) + "," + std::to_string(int(y / kRoomCell));
    map.places.push_back({std::array<double, 3>{x, y, 1.2 + kFloorHeight * floor}, room});
  }
  for (int q = 0; q < kQueries; ++q) map.queries.push_back(bench::random_descriptor(random));
  return map;
}

BenchMap& bench_map(int references) {
  static std::map<int, BenchMap> maps;
  auto it = maps.find(references);
  if (it == maps.end()) it = maps.emplace(references, make_map(references)).first;
  return it->second;
}

// The map with its index, graph and each query's candidates.
const BenchMap& filter_map(int references) {
  BenchMap& map = bench_map(references);
  if (!map.graph) {
    map.index = std::make_unique<ReferenceIndex>(map.references, map.rooms);
    map.graph = std::make_unique<TransitionGraph>(TransitionGraph::of_places(map.places, 1.0));
    for (const Descriptor& q : map.queries) {
      std::vector<RankedReference>& c = map.candidates.emplace_back();
      for (const Match& m : map.index->top_n(q, map.rooms, kFilterCandidates)) c.push_back({m.reference, m.score.total, m.score});
    }
  }
  return map;
}

void BM_TransitionPrecompute(benchmark::State& state) {
  const BenchMap& map = bench_map(static_cast<int>(state.range(0)));
  std::size_t transitions = 0;
  for (auto _ : state) transitions = TransitionGraph::of_places(map.places, 1.0).transitions();
  state.counters["transitions"] = double(transitions);
}
BENCHMARK(BM_TransitionPrecompute)->Arg(100'000)->Arg(1'000'000)->Unit(benchmark::kMillisecond)->Iterations(1);

// What a localizer does with the graph a map keeps: parse (and check) its bytes.
void BM_TransitionParse(benchmark::State& state) {
  const std::vector<std::byte> bytes = filter_map(static_cast<int>(state.range(0))).graph->bytes();
  for (auto _ : state) benchmark::DoNotOptimize(TransitionGraph::of_bytes(bytes, "bench").size());
  state.counters["bytes"] = double(bytes.size());
}
BENCHMARK(BM_TransitionParse)->Arg(100'000)->Arg(1'000'000)->Unit(benchmark::kMillisecond)->Iterations(1);

// One frame: the forward update of given candidates.
void BM_FilterUpdate(benchmark::State& state) {
  const BenchMap& map = filter_map(static_cast<int>(state.range(0)));
  ForwardFilter filter(*map.graph, {.temperature = emission_temperature(MatchMode::Semantic)});
  int q = 0;
  std::size_t listed = 0;
  for (auto _ : state) {
    listed = filter.update(map.candidates[q++ % kQueries]).listed.size();
    benchmark::DoNotOptimize(listed);
  }
  state.counters["listed_states"] = double(listed);
}
BENCHMARK(BM_FilterUpdate)->Arg(100'000)->Arg(1'000'000)->Unit(benchmark::kMillisecond);

// One frame: the candidates' S_sem from the reference index, then the forward update.
void BM_FilterFrame(benchmark::State& state) {
  const BenchMap& map = filter_map(static_cast<int>(state.range(0)));
  ForwardFilter filter(*map.graph, {.temperature = emission_temperature(MatchMode::Semantic)});
  int q = 0;
  std::vector<RankedReference> candidates;
  std::size_t listed = 0;
  for (auto _ : state) {
    candidates.clear();
    for (const Match& m : map.index->top_n(map.queries[q++ % kQueries], map.rooms, kFilterCandidates))
      candidates.push_back({m.reference, m.score.total, m.score});
    listed = filter.update(candidates).listed.size();
    benchmark::DoNotOptimize(listed);
  }
  state.counters["listed_states"] = double(listed);
}
BENCHMARK(BM_FilterFrame)->Arg(100'000)->Arg(1'000'000)->Unit(benchmark::kMillisecond);

// The smoother over a sequence of kQueries frames (forward and backward).
void BM_SmoothFrame(benchmark::State& state) {
  const BenchMap& map = filter_map(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(smooth(*map.graph, {.temperature = emission_temperature(MatchMode::Semantic)}, map.candidates));
  state.SetItemsProcessed(state.iterations() * kQueries);  // frames per second of CPU time
}
BENCHMARK(BM_SmoothFrame)->Arg(100'000)->Arg(1'000'000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fmloc
