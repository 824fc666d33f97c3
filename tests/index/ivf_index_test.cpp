#include "index/ivf_index.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

constexpr int kDim = 32;

void normalize(float* v) {
  double norm = 0;
  for (int i = 0; i < kDim; ++i) norm += double{v[i]} * v[i];
  for (int i = 0; i < kDim; ++i) v[i] = static_cast<float>(v[i] / std::sqrt(norm));
}

// Unit vectors along a random walk, each near the one before, as a robot's map; `step` sets how near.
std::vector<float> walk(int count, double step, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<float> normal;
  std::vector<float> out(static_cast<std::size_t>(count) * kDim);
  for (int i = 0; i < kDim; ++i) out[i] = normal(random);
  normalize(out.data());
  for (int r = 1; r < count; ++r) {
    for (int i = 0; i < kDim; ++i) out[r * kDim + i] = out[(r - 1) * kDim + i] + static_cast<float>(step) * normal(random);
    normalize(out.data() + r * kDim);
  }
  return out;
}

// Queries: every 7th vector with noise.
std::vector<float> queries_near(const std::vector<float>& vectors, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<float> normal;
  std::vector<float> out;
  for (std::size_t r = 0; r * kDim < vectors.size(); r += 7) {
    for (int i = 0; i < kDim; ++i) out.push_back(vectors[r * kDim + i] + 0.05f * normal(random));
    normalize(out.data() + out.size() - kDim);
  }
  return out;
}

float dot(const float* a, const float* b) {
  float s = 0;
  for (int i = 0; i < kDim; ++i) s += a[i] * b[i];
  return s;
}

// The k best of `ids` by inner product with the query (ties by row), as exact search ranks.
std::vector<std::int64_t> best(const std::vector<float>& vectors, const float* query, std::vector<std::int64_t> ids,
                               int k) {
  const auto better = [&](std::int64_t a, std::int64_t b) {
    const float da = dot(query, &vectors[a * kDim]), db = dot(query, &vectors[b * kDim]);
    return da != db ? da > db : a < b;
  };
  const auto end = ids.begin() + std::min<std::size_t>(k, ids.size());
  std::partial_sort(ids.begin(), end, ids.end(), better);
  ids.erase(end, ids.end());
  return ids;
}

struct Agreement {
  double recall = 0;  // of the exact top 10
  int top1_equal = 0, queries = 0;
};

Agreement agreement(const IvfIndex& index, const std::vector<float>& vectors, const std::vector<float>& queries,
                    int nprobe) {
  const int n = static_cast<int>(queries.size() / kDim);
  std::vector<std::vector<std::int64_t>> candidates(n);
  index.probe(queries.data(), n, nprobe, candidates);
  std::vector<std::int64_t> all(vectors.size() / kDim);
  std::iota(all.begin(), all.end(), 0);
  Agreement a{.queries = n};
  int found = 0;
  for (int q = 0; q < n; ++q) {
    const std::vector<std::int64_t> exact = best(vectors, &queries[q * kDim], all, 10);
    const std::vector<std::int64_t> approximate = best(vectors, &queries[q * kDim], candidates[q], 10);
    for (const std::int64_t r : exact) found += std::ranges::count(approximate, r);
    a.top1_equal += !approximate.empty() && approximate.front() == exact.front();
  }
  a.recall = static_cast<double>(found) / (10.0 * n);
  return a;
}

VectorRow rows_of(const std::vector<float>& vectors) {
  return [&vectors](std::int64_t r) { return &vectors[r * kDim]; };
}

TEST(IvfIndex, ProbingEveryListIsExactSearch) {
  const std::vector<float> vectors = walk(3000, 0.08, 1);
  const IvfIndex index = IvfIndex::build(rows_of(vectors), 3000, kDim, IndexMetric::InnerProduct);
  EXPECT_EQ(index.nlist(), 55);  // sqrt(3000)
  const std::vector<float> queries = queries_near(vectors, 2);
  const Agreement all = agreement(index, vectors, queries, index.nlist());
  EXPECT_EQ(all.recall, 1.0);
  EXPECT_EQ(all.top1_equal, all.queries);
}

TEST(IvfIndex, AFewListsFindTheExactTopTenOnAWalk) {
  const std::vector<float> vectors = walk(3000, 0.08, 3);
  const IvfIndex index = IvfIndex::build(rows_of(vectors), 3000, kDim, IndexMetric::InnerProduct);
  const Agreement some = agreement(index, vectors, queries_near(vectors, 4), 16);
  EXPECT_GE(some.recall, 0.99);
  EXPECT_EQ(some.top1_equal, some.queries);
  // One list is not enough: the test can tell an index that finds them from one that does not.
  EXPECT_LT(agreement(index, vectors, queries_near(vectors, 4), 1).recall, 0.99);
}

TEST(IvfIndex, StoredFormRoundTrips) {
  const std::vector<float> vectors = walk(500, 0.1, 5);
  const IvfIndex index = IvfIndex::build(rows_of(vectors), 500, kDim, IndexMetric::L2, {.nlist = 10});
  const std::vector<std::byte> bytes = index.serialize();
  EXPECT_EQ(bytes.size(), 32u + 10 * kDim * 4 + 500 * 4);
  const IvfIndex loaded = IvfIndex::parse(bytes, 500, kDim, IndexMetric::L2, "m.fmloc");
  EXPECT_EQ(loaded.serialize(), bytes);
  const std::vector<float> queries = queries_near(vectors, 6);
  const int n = static_cast<int>(queries.size() / kDim);
  std::vector<std::vector<std::int64_t>> a(n), b(n);
  index.probe(queries.data(), n, 3, a);
  loaded.probe(queries.data(), n, 3, b);
  EXPECT_EQ(a, b);
}

void expect_error(std::vector<std::byte> bytes, std::int64_t count, IndexMetric metric, const std::string& why) {
  try {
    IvfIndex::parse(bytes, count, kDim, metric, "m.fmloc");
    ADD_FAILURE() << "parsed: " << why;
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "m.fmloc: the stored global index " + why + " (run fmloc map index again)");
  }
}

TEST(IvfIndex, BrokenStoredFormsAreOneErrorNamingTheMap) {
  const std::vector<float> vectors = walk(100, 0.1, 7);
  const std::vector<std::byte> good =
      IvfIndex::build(rows_of(vectors), 100, kDim, IndexMetric::InnerProduct, {.nlist = 4}).serialize();
  expect_error({good.begin(), good.begin() + 20}, 100, IndexMetric::InnerProduct, "is not one (no FMLOCIVF header)");
  expect_error({good.begin(), good.end() - 1}, 100, IndexMetric::InnerProduct, "has 943 bytes, not 944");
  expect_error(good, 101, IndexMetric::InnerProduct, "is for 100 vectors of 32 dimensions, not 101 of 32");
  expect_error(good, 100, IndexMetric::L2, "is for another metric");
  std::vector<std::byte> bad = good;
  bad.end()[-4] = std::byte{9};  // the last vector's list (little-endian), of 4
  expect_error(bad, 100, IndexMetric::InnerProduct, "names list 9 of 4");
  bad = good;
  std::fill_n(bad.begin() + 32, 4, std::byte{0xff});  // a NaN centroid
  expect_error(bad, 100, IndexMetric::InnerProduct, "has a centroid that is not finite");
  bad = good;
  bad[20] = std::byte{0};  // nlist 0
  expect_error(bad, 100, IndexMetric::InnerProduct, "has 0 lists for 100 vectors");
}

}  // namespace
}  // namespace fmloc
