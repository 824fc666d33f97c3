// Patch-NetVLAD's matching as feature_match.py, local_matcher.py and patch_matcher.py compute it.
#include "patchnetvlad/match.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include <opencv2/calib3d.hpp>

#include "fmloc/core.hpp"
#include "io/cpu_features.hpp"
#include "io/parallel.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace fmloc {

namespace {

// The dot products of torch.matmul(qfeat, dbfeat) as BLAS sgemm kernels form them: one float32
// accumulator per product, fused multiply-adds in the order of the dimensions. Close to the
// reference's to the last bit is what keeps the nearest-neighbour decisions (and their float32 ties)
// the same. `qt` is [rows][dim] (rows a multiple of 4), `d` [dim][columns] (columns a multiple of
// 16); `out` [rows][columns].
constexpr int kRowBlock = 4, kColumnBlock = 16;

void dot_products_baseline(const float* qt, const float* d, int rows, int columns, int dim, float* out) {
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < columns; ++j) {
      float acc = 0;
      for (int k = 0; k < dim; ++k) acc = std::fma(qt[static_cast<std::size_t>(i) * dim + k], d[static_cast<std::size_t>(k) * columns + j], acc);
      out[static_cast<std::size_t>(i) * columns + j] = acc;
    }
}

#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) void dot_products_avx2(const float* qt, const float* d, int rows, int columns,
                                                           int dim, float* out) {
  for (int j = 0; j < columns; j += kColumnBlock)
    for (int i = 0; i < rows; i += kRowBlock) {
      __m256 acc[kRowBlock][2];
      for (auto& row : acc) row[0] = row[1] = _mm256_setzero_ps();
      const float* q = qt + static_cast<std::size_t>(i) * dim;
      for (int k = 0; k < dim; ++k) {
        const float* dk = d + static_cast<std::size_t>(k) * columns + j;
        const __m256 d0 = _mm256_loadu_ps(dk), d1 = _mm256_loadu_ps(dk + 8);
        for (int r = 0; r < kRowBlock; ++r) {
          const __m256 qk = _mm256_broadcast_ss(q + static_cast<std::size_t>(r) * dim + k);
          acc[r][0] = _mm256_fmadd_ps(qk, d0, acc[r][0]);
          acc[r][1] = _mm256_fmadd_ps(qk, d1, acc[r][1]);
        }
      }
      for (int r = 0; r < kRowBlock; ++r) {
        float* o = out + static_cast<std::size_t>(i + r) * columns + j;
        _mm256_storeu_ps(o, acc[r][0]);
        _mm256_storeu_ps(o + 8, acc[r][1]);
      }
    }
}
#endif

int round_up(int n, int m) { return (n + m - 1) / m * m; }

// torch.min / argmin's choice: the first minimum, a NaN before anything.
bool nearer(float value, float best) { return !std::isnan(best) && (std::isnan(value) || value < best); }

void check_features(const PatchFeatures& f, const char* which) {
  if (!f.data || f.dim <= 0 || f.patches <= 0)
    throw Error(fmt::format("Patch-NetVLAD {} features are empty ({} x {})", which, f.dim, f.patches));
}

}  // namespace

PatchGrid patchnetvlad_patch_grid(const PatchNetVladConfig& config, int patch_size, int stride) {
  // Python's int() of a positive float division: a floor.
  const int height = config.match_resize_height / 16, width = config.match_resize_width / 16;
  PatchGrid grid;
  grid.rows = static_cast<int>(static_cast<double>(height - patch_size) / stride + 1);
  grid.columns = static_cast<int>(static_cast<double>(width - patch_size) / stride + 1);
  if (grid.rows <= 0 || grid.columns <= 0)
    throw Error(fmt::format("Patch-NetVLAD patch size {} does not fit the {}x{} keypoint grid of [feature_match] {}x{}",
                            patch_size, width, height, config.match_resize_width, config.match_resize_height));
  const std::size_t n = static_cast<std::size_t>(grid.rows) * grid.columns;
  grid.x.assign(n, 0);
  grid.y.assign(n, 0);
  grid.j.assign(n, 0);
  grid.i.assign(n, 0);
  std::size_t k = 0;
  for (int i = 0; i < grid.rows; i += stride)
    for (int j = 0; j < grid.columns; j += stride, ++k) {
      // The mean of the receptive boxes' edges 16 j - 90 and 16 (j + P - 1) + 105: 16 j + 8 P - 0.5,
      // stored in an int array.
      grid.x[k] = (32 * j + 16 * patch_size - 1) / 2;
      grid.y[k] = (32 * i + 16 * patch_size - 1) / 2;
      grid.j[k] = j;
      grid.i[k] = i;
    }
  return grid;
}

MutualMatches mutual_nearest_neighbours(const PatchFeatures& query, const PatchFeatures& index) {
  check_features(query, "query");
  check_features(index, "index");
  if (query.dim != index.dim)
    throw Error(fmt::format("Patch-NetVLAD query features have {} dimensions, the index features {}", query.dim, index.dim));
  const int dim = query.dim, nq = query.patches, nd = index.patches;
  const int rows = round_up(nq, kRowBlock), columns = round_up(nd, kColumnBlock);
  std::vector<float> qt(static_cast<std::size_t>(rows) * dim, 0.0f), d(static_cast<std::size_t>(dim) * columns, 0.0f);
  for (int k = 0; k < dim; ++k)
    for (int i = 0; i < nq; ++i) qt[static_cast<std::size_t>(i) * dim + k] = query.data[static_cast<std::size_t>(k) * nq + i];
  for (int k = 0; k < dim; ++k)
    std::copy_n(index.data + static_cast<std::size_t>(k) * nd, nd, d.begin() + static_cast<std::ptrdiff_t>(k) * columns);
  std::vector<float> dist(static_cast<std::size_t>(rows) * columns);
#if defined(__x86_64__)
  if (vector_isa() != VectorIsa::Baseline)
    dot_products_avx2(qt.data(), d.data(), rows, columns, dim, dist.data());
  else
#endif
    dot_products_baseline(qt.data(), d.data(), rows, columns, dim, dist.data());

  std::vector<int> fw(nd, 0), bw(nq, 0);
  std::vector<float> column_best(nd);
  for (int i = 0; i < nq; ++i) {
    float* row = dist.data() + static_cast<std::size_t>(i) * columns;
    float row_best = 0;
    for (int j = 0; j < nd; ++j) {
      // torch: 2 - 2 * mul + 1e-9, each step rounded to float32, then sqrt.
      const float v = std::sqrt((2.0f - 2.0f * row[j]) + 1e-9f);
      if (j == 0 || nearer(v, row_best)) row_best = v, bw[i] = j;
      if (i == 0 || nearer(v, column_best[j])) column_best[j] = v, fw[j] = i;
    }
  }
  MutualMatches matches;
  for (int m = 0; m < nd; ++m)
    if (bw[fw[m]] == m) {
      matches.index.push_back(m);
      matches.query.push_back(fw[m]);
    }
  return matches;
}

double ransac_score(const PatchGrid& grid, int stride, const MutualMatches& matches, int query_patches, int& inliers) {
  inliers = 0;
  if (matches.index.size() <= 3) return 0;  // a homography needs four points
  std::vector<cv::Point2f> index_points, query_points;
  for (std::size_t n = 0; n < matches.index.size(); ++n) {
    index_points.emplace_back(static_cast<float>(grid.x[matches.index[n]]), static_cast<float>(grid.y[matches.index[n]]));
    query_points.emplace_back(static_cast<float>(grid.x[matches.query[n]]), static_cast<float>(grid.y[matches.query[n]]));
  }
  cv::Mat mask;
  // 1.5 strides of conv5_3 cells (16 px) in image space. OpenCV seeds RANSAC's generator on every
  // call, so the same points in the same order give the official inliers.
  const cv::Mat homography = cv::findHomography(index_points, query_points, cv::RANSAC, 16 * stride * 1.5, mask);
  // A failed estimate (which would crash the official code) counts as no inliers.
  if (!homography.empty() && !mask.empty()) inliers = cv::countNonZero(mask);
  return -static_cast<double>(inliers) / query_patches;
}

double numpy_sum(const double* values, std::size_t n, std::size_t stride) {
  const auto at = [&](std::size_t k) { return values[k * stride]; };
  if (n < 8) {
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) sum += at(k);
    return sum;
  }
  if (n <= 128) {
    double r[8];
    for (std::size_t u = 0; u < 8; ++u) r[u] = at(u);
    std::size_t k = 8;
    for (; k < n - n % 8; k += 8)
      for (std::size_t u = 0; u < 8; ++u) r[u] += at(k + u);
    double sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; k < n; ++k) sum += at(k);
    return sum;
  }
  std::size_t half = n / 2;
  half -= half % 8;
  return numpy_sum(values, half, stride) + numpy_sum(values + half * stride, n - half, stride);
}

double spatial_score(const PatchGrid& grid, const MutualMatches& matches, int query_patches) {
  const std::size_t n = matches.index.size();
  if (n == 0) return 0;
  std::vector<double> dx(n), dy(n);
  for (std::size_t k = 0; k < n; ++k) {
    dx[k] = grid.j[matches.index[k]] - grid.j[matches.query[k]];
    dy[k] = grid.i[matches.index[k]] - grid.i[matches.query[k]];
  }
  const double mean_x = numpy_sum(dx.data(), n) / static_cast<double>(n);
  const double mean_y = numpy_sum(dy.data(), n) / static_cast<double>(n);
  const double xmax = *std::ranges::max_element(grid.j), ymax = *std::ranges::max_element(grid.i);
  std::vector<double> s(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double rx = xmax - std::abs(dx[k] - mean_x), ry = ymax - std::abs(dy[k] - mean_y);
    s[k] = rx * rx + ry * ry;
  }
  return -numpy_sum(s.data(), n) / query_patches;
}

std::vector<double> normalised_scores(std::span<const double> raw, int sizes, std::span<const double> weights) {
  const std::size_t candidates = raw.size() / sizes;
  std::vector<double> out(candidates, 0.0), centred(candidates);
  for (int p = 0; p < sizes; ++p) {
    const double mean = numpy_sum(raw.data() + p, candidates, sizes) / static_cast<double>(candidates);
    for (std::size_t c = 0; c < candidates; ++c) {
      const double x = raw[c * sizes + p] - mean;
      centred[c] = x * x;
    }
    const double std = std::sqrt(numpy_sum(centred.data(), candidates) / static_cast<double>(candidates));
    if (std == 0) continue;  // every candidate scores the same here: no say in the order (numpy: NaN)
    for (std::size_t c = 0; c < candidates; ++c) out[c] = out[c] + weights[p] * ((raw[c * sizes + p] - mean) / std);
  }
  return out;
}

NearestRows nearest_l2(const float* queries, int query_count, const float* index, int index_count, int dim, int k) {
  NearestRows nearest;
  std::vector<float> l2(index_count);
  std::vector<int> order(index_count);
  for (int q = 0; q < query_count; ++q) {
    const float* x = queries + static_cast<std::size_t>(q) * dim;
    for (int r = 0; r < index_count; ++r) {
      const float* y = index + static_cast<std::size_t>(r) * dim;
      double sum = 0;
      for (int c = 0; c < dim; ++c) {
        const double e = static_cast<double>(x[c]) - y[c];
        sum += e * e;
      }
      l2[r] = static_cast<float>(sum);
    }
    std::iota(order.begin(), order.end(), 0);
    // faiss's heaps compare (distance, id): equal distances come out by ascending row.
    std::ranges::stable_sort(order, [&](int a, int b) { return l2[a] < l2[b]; });
    for (int n = 0; n < k; ++n) {
      nearest.rows.push_back(order[n]);
      nearest.l2sq.push_back(l2[order[n]]);
    }
  }
  return nearest;
}

std::vector<PatchNetVladScore> score_patchnetvlad_candidates(const PatchNetVladConfig& config,
                                                             std::span<const PatchFeatures> query,
                                                             std::span<const PatchFeatures> candidates, int threads) {
  config.check();
  if (config.pooling != "patchnetvlad")
    throw Error(fmt::format("PatchNetVladConfig::pooling is '{}': reranking needs patchnetvlad's patch features",
                            printable(config.pooling)));
  const int sizes = static_cast<int>(config.patch_sizes.size());
  if (query.size() != static_cast<std::size_t>(sizes) || candidates.size() % sizes != 0)
    throw Error(fmt::format("Patch-NetVLAD scoring needs features of {} patch sizes per image", sizes));
  // Every image's patches must be the [feature_match] grid's: the matcher looks its keypoints up.
  std::vector<PatchGrid> grids;
  for (int p = 0; p < sizes; ++p) grids.push_back(patchnetvlad_patch_grid(config, config.patch_sizes[p], config.strides[p]));
  const auto check_patches = [&](const PatchFeatures& f, int p, const std::string& which) {
    if (f.patches != static_cast<int>(grids[p].x.size()))
      throw Error(fmt::format("Patch-NetVLAD {} features of patch size {} have {} patches; the keypoint grid of [feature_match] "
                              "{}x{} has {}",
                              which, config.patch_sizes[p], f.patches, config.match_resize_width,
                              config.match_resize_height, grids[p].x.size()));
  };
  for (int p = 0; p < sizes; ++p) check_patches(query[p], p, "query");
  const bool ransac = config.matcher == PatchMatcher::ransac;
  const int count = static_cast<int>(candidates.size()) / sizes;
  std::vector<PatchNetVladScore> scores(count);
  for (PatchNetVladScore& s : scores) {
    s.mutuals.assign(sizes, 0);
    s.raw.assign(sizes, 0.0);
    if (ransac) s.inliers.assign(sizes, 0);
  }
  parallel_for(
      count * sizes,
      [&](int task) {
        const int c = task / sizes, p = task % sizes;
        const PatchFeatures& index = candidates[task];
        check_patches(index, p, fmt::format("candidate {}", c));
        const MutualMatches matches = mutual_nearest_neighbours(query[p], index);
        PatchNetVladScore& s = scores[c];
        s.mutuals[p] = static_cast<int>(matches.index.size());
        s.raw[p] = ransac ? ransac_score(grids[p], config.strides[p], matches, query[p].patches, s.inliers[p])
                          : spatial_score(grids[p], matches, query[p].patches);
      },
      threads);
  std::vector<double> raw;
  for (const PatchNetVladScore& s : scores) raw.insert(raw.end(), s.raw.begin(), s.raw.end());
  const std::vector<double> normalized = normalised_scores(raw, sizes, config.patch_weights);
  for (int c = 0; c < count; ++c) {
    scores[c].normalized = normalized[c];
    for (int p = 0; p < sizes; ++p) scores[c].weighted += config.patch_weights[p] * scores[c].raw[p];
  }
  return scores;
}

std::vector<int> patchnetvlad_order(std::span<const PatchNetVladScore> scores) {
  std::vector<int> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  // np.argsort's quicksort is an insertion sort, so stable, up to 16 candidates; beyond, ties
  // keep the NetVLAD order here.
  std::ranges::stable_sort(order, [&](int a, int b) { return scores[a].normalized < scores[b].normalized; });
  return order;
}

}  // namespace fmloc
