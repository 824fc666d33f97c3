// Global retrieval with FAISS (docs/performance.md, "Global retrieval with FAISS"): fmloc's
// inverted file (index/ivf_index.hpp) against exact search, as MapMatcher::global_top runs both,
// over N unit vectors of 512 dimensions: a random walk (each frame near the one before, as a
// robot's map) and, as the worst case, independent random unit vectors. Queries are map frames
// plus noise. Prints recall@10 against exact search, the median latency per query on one thread,
// the build time and the bytes stored, at fmloc's defaults and at FAISS's (nprobe 1).
// Usage: global_index_bench [N [QUERIES]]   (default 100000 200)
#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <random>

#include "descriptor/embedding_math.hpp"
#include "index/ivf_index.hpp"

namespace fmloc {
namespace {

constexpr int kDim = 512;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

void normalize(float* v) {
  double norm = 0;
  for (int i = 0; i < kDim; ++i) norm += double{v[i]} * v[i];
  for (int i = 0; i < kDim; ++i) v[i] = static_cast<float>(v[i] / std::sqrt(norm));
}

// Unit vectors: a walk (step: the noise's norm against the unit previous frame) or independent.
std::vector<float> vectors(std::int64_t count, bool walk, std::mt19937& random) {
  std::normal_distribution<float> normal;
  const float step = 0.2f / std::sqrt(static_cast<float>(kDim));  // neighbours at cosine ~0.98
  std::vector<float> out(count * kDim);
  for (std::int64_t r = 0; r < count; ++r) {
    float* v = &out[r * kDim];
    const float* previous = walk && r > 0 ? v - kDim : nullptr;
    for (int i = 0; i < kDim; ++i) v[i] = previous ? previous[i] + step * normal(random) : normal(random);
    normalize(v);
  }
  return out;
}

std::vector<float> queries_near(const std::vector<float>& map, int n, std::mt19937& random) {
  std::normal_distribution<float> normal;
  std::uniform_int_distribution<std::int64_t> pick(0, static_cast<std::int64_t>(map.size() / kDim) - 1);
  const float noise = 0.2f / std::sqrt(static_cast<float>(kDim));
  std::vector<float> out(static_cast<std::size_t>(n) * kDim);
  for (int q = 0; q < n; ++q) {
    const std::int64_t r = pick(random);
    for (int i = 0; i < kDim; ++i) out[q * kDim + i] = map[r * kDim + i] + noise * normal(random);
    normalize(&out[q * kDim]);
  }
  return out;
}

// The 10 best of the candidates by exact cosine, as MapMatcher::global_top ranks.
std::vector<std::int64_t> top10(const std::vector<float>& map, const float* q, std::vector<std::int64_t> candidates) {
  std::vector<std::pair<std::int64_t, double>> scored;
  scored.reserve(candidates.size());
  for (const std::int64_t r : candidates)
    scored.emplace_back(r, dot(std::span(q, kDim), std::span(&map[r * kDim], kDim)));
  const auto better = [](const auto& a, const auto& b) { return a.second != b.second ? a.second > b.second : a.first < b.first; };
  const auto end = scored.begin() + std::min<std::size_t>(10, scored.size());
  std::partial_sort(scored.begin(), end, scored.end(), better);
  std::vector<std::int64_t> out;
  for (auto it = scored.begin(); it != end; ++it) out.push_back(it->first);
  return out;
}

double median(std::vector<double> v) {
  std::ranges::sort(v);
  return v[v.size() / 2];
}

void run(std::int64_t count, int queries, bool walk) {
  std::mt19937 random(7);
  const std::vector<float> map = vectors(count, walk, random);
  const std::vector<float> q = queries_near(map, queries, random);
  std::vector<std::int64_t> all(count);
  for (std::int64_t r = 0; r < count; ++r) all[r] = r;
  omp_set_num_threads(1);
  std::vector<std::vector<std::int64_t>> exact;
  std::vector<double> exact_ms;
  for (int i = 0; i < queries; ++i) {
    const auto start = Clock::now();
    exact.push_back(top10(map, &q[i * kDim], all));
    exact_ms.push_back(1e3 * seconds_since(start));
  }
  fmt::print("\n{} x {} {}: exact search {:.2f} ms per query (median, one thread)\n", count, kDim,
             walk ? "random walk" : "random unit vectors", median(exact_ms));
  fmt::print("| nlist | nprobe | recall@10 | top-1 equal | ms per query | build s | MB stored |\n|---|---|---|---|---|---|---|\n");
  const VectorRow row = [&map](std::int64_t r) { return &map[r * kDim]; };
  const int root = static_cast<int>(std::lround(std::sqrt(static_cast<double>(count))));
  for (const int nlist : {root, 4 * root}) {
    omp_set_num_threads(omp_get_num_procs());  // building: every core
    const auto start = Clock::now();
    const IvfIndex index = IvfIndex::build(row, count, kDim, IndexMetric::InnerProduct, {.nlist = nlist});
    const double build_s = seconds_since(start);
    const double mb = index.serialize().size() / 1e6;
    omp_set_num_threads(1);
    for (const int nprobe : {1, 8, 32, 64}) {
      int found = 0, top1 = 0;
      std::vector<double> ms;
      for (int i = 0; i < queries; ++i) {
        const auto t = Clock::now();
        std::vector<std::int64_t> candidates;
        index.probe(&q[i * kDim], 1, nprobe, std::span(&candidates, 1));
        const std::vector<std::int64_t> got = top10(map, &q[i * kDim], std::move(candidates));
        ms.push_back(1e3 * seconds_since(t));
        for (const std::int64_t r : exact[i]) found += std::ranges::count(got, r);
        top1 += !got.empty() && got.front() == exact[i].front();
      }
      fmt::print("| {} | {}{} | {:.3f} | {}/{} | {:.2f} | {:.1f} | {:.1f} |\n", nlist, nprobe,
                 nprobe == 1 ? " (FAISS)" : nprobe == 32 ? " (fmloc)" : "", found / (10.0 * queries), top1, queries,
                 median(ms), build_s, mb);
      std::fflush(stdout);
    }
  }
}

}  // namespace
}  // namespace fmloc

int main(int argc, char** argv) {
  const std::int64_t count = argc > 1 ? std::atoll(argv[1]) : 100000;
  const int queries = argc > 2 ? std::atoi(argv[2]) : 200;
  fmloc::run(count, queries, true);
  fmloc::run(count, queries, false);
}
