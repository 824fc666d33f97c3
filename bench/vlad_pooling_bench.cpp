// Patch-NetVLAD's pooling at the size of a real model and image: 64 clusters of 512 dimensions
// over conv5_3 of a 640 x 480 image (40 x 30), the performance preset's patch sizes 2, 5 and 8 at
// stride 1: about 0.5 GB of buffers. Fresh: a new VladPooling per image, as every image's pooling
// allocated its buffers before; Reused: one VladPooling for all (what the extractor keeps). Run
// them alternately (--benchmark_enable_random_interleaving=true --benchmark_repetitions=N).
#include <benchmark/benchmark.h>

#include <random>

#include "patchnetvlad/network.hpp"

namespace fmloc {
namespace {

constexpr int kClusters = 64, kDim = 512, kWidth = 40, kHeight = 30;
const std::vector<int> kPatchSizes = {2, 5, 8}, kStrides = {1, 1, 1};

std::vector<float> values(std::size_t n, std::mt19937& random) {
  std::normal_distribution<float> normal;
  std::vector<float> v(n);
  for (float& x : v) x = normal(random);
  return v;
}

struct Inputs {
  PatchNetVladWeights weights;
  std::vector<float> conv5;
  Inputs() {
    std::mt19937 random(1);
    weights.clusters = kClusters;
    weights.dim = kDim;
    weights.centroids = values(std::size_t{kClusters} * kDim, random);
    weights.assign = values(std::size_t{kClusters} * kDim, random);
    conv5 = values(std::size_t{kDim} * kWidth * kHeight, random);
  }
};
const Inputs& inputs() {
  static const Inputs in;
  return in;
}

void Fresh(benchmark::State& state) {
  for (auto _ : state) {
    VladPooling pooling;
    benchmark::DoNotOptimize(pooling.run(inputs().weights, inputs().conv5, kWidth, kHeight, kPatchSizes, kStrides).global[0]);
  }
}

void Reused(benchmark::State& state) {
  VladPooling pooling;
  for (auto _ : state)
    benchmark::DoNotOptimize(pooling.run(inputs().weights, inputs().conv5, kWidth, kHeight, kPatchSizes, kStrides).global[0]);
}

BENCHMARK(Fresh)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(Reused)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace fmloc
