// The parts of IvfIndex that run FAISS: k-means and the nearest centroids.
#include <faiss/Clustering.h>
#include <faiss/IndexFlat.h>
#include <faiss/utils/distances.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "index/ivf_index.hpp"

namespace fmloc {
namespace {

// The given rows of the vectors, one after another, as FAISS takes them.
std::vector<float> gather(const VectorRow& row, std::span<const std::int64_t> rows, int dim) {
  std::vector<float> out(rows.size() * dim);
  for (std::size_t i = 0; i < rows.size(); ++i) std::memcpy(out.data() + i * dim, row(rows[i]), dim * sizeof(float));
  return out;
}

// The k nearest centroids of each of the n vectors x.
void nearest(IndexMetric metric, const float* x, std::size_t n, const std::vector<float>& centroids, int dim, int k,
             std::vector<std::int64_t>& ids) {
  const std::size_t nlist = centroids.size() / dim;
  std::vector<float> distances(n * k);
  ids.resize(n * k);
  if (metric == IndexMetric::InnerProduct)
    faiss::knn_inner_product(x, centroids.data(), dim, n, nlist, k, distances.data(), ids.data());
  else
    faiss::knn_L2sqr(x, centroids.data(), dim, n, nlist, k, distances.data(), ids.data());
}

}  // namespace

IvfIndex IvfIndex::build(const VectorRow& row, std::int64_t count, int dim, IndexMetric metric,
                         const IvfBuildOptions& options) {
  const int nlist = static_cast<int>(std::clamp<std::int64_t>(
      options.nlist > 0 ? options.nlist : std::llround(std::sqrt(static_cast<double>(count))), 1, count));
  const std::int64_t samples = std::min<std::int64_t>(count, std::int64_t{nlist} * options.train_points_per_list);
  std::vector<std::int64_t> rows(samples);
  for (std::int64_t i = 0; i < samples; ++i) rows[i] = i * count / samples;  // even over the map
  const std::vector<float> sample = gather(row, rows, dim);

  faiss::ClusteringParameters parameters;
  parameters.spherical = metric == IndexMetric::InnerProduct;
  parameters.seed = options.seed;
  parameters.max_points_per_centroid = options.train_points_per_list;
  parameters.min_points_per_centroid = 1;  // small maps: no warning on stderr
  faiss::Clustering clustering(dim, nlist, parameters);
  faiss::IndexFlat quantizer(dim, metric == IndexMetric::InnerProduct ? faiss::METRIC_INNER_PRODUCT : faiss::METRIC_L2);
  clustering.train(samples, sample.data(), quantizer);

  std::vector<std::uint32_t> lists(count);
  constexpr std::int64_t kBatch = 4096;
  std::vector<std::int64_t> ids;
  for (std::int64_t first = 0; first < count; first += kBatch) {
    const std::int64_t n = std::min(kBatch, count - first);
    rows.resize(n);
    for (std::int64_t i = 0; i < n; ++i) rows[i] = first + i;
    const std::vector<float> batch = gather(row, rows, dim);
    nearest(metric, batch.data(), n, clustering.centroids, dim, 1, ids);
    for (std::int64_t i = 0; i < n; ++i) lists[first + i] = static_cast<std::uint32_t>(ids[i]);
  }
  return IvfIndex(dim, metric, std::move(clustering.centroids), std::move(lists));
}

void IvfIndex::probe(const float* queries, int n, int nprobe, std::span<std::vector<std::int64_t>> candidates) const {
  const int k = std::clamp(nprobe, 1, nlist());
  std::vector<std::int64_t> ids;
  nearest(metric_, queries, n, centroids_, dim_, k, ids);
  for (int q = 0; q < n; ++q)
    for (int j = 0; j < k; ++j) {
      const std::int64_t l = ids[static_cast<std::size_t>(q) * k + j];
      if (l < 0) continue;  // FAISS's filler where fewer than k are found
      candidates[q].insert(candidates[q].end(), members_.begin() + offsets_[l], members_.begin() + offsets_[l + 1]);
    }
}

}  // namespace fmloc
