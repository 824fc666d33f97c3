#pragma once
// The pieces of Patch-NetVLAD's matching (fmloc/patchnetvlad.hpp), each as the official code
// computes it, for the matcher and its tests.
#include <cstddef>
#include <span>
#include <vector>

#include "fmloc/patchnetvlad.hpp"

namespace fmloc {

// calc_keypoint_centers_from_patches for one patch size and stride on the [feature_match] grid
// (int(imageresize / 16) cells): x and y of each patch centre in resized-image pixels, truncated
// to int (16 j + 8 P - 1), and its grid column j and row i. The official loop's quirk with a
// stride above 1 (it steps by the stride through ranges that already count strided patches, so
// trailing entries stay 0) is kept: these are the positions its matcher uses.
struct PatchGrid {
  int rows = 0, columns = 0;   // Hout, Wout
  std::vector<int> x, y;       // keypoints, rows * columns of each
  std::vector<int> j, i;       // indices
};
PatchGrid patchnetvlad_patch_grid(const PatchNetVladConfig& config, int patch_size, int stride);

// Mutual nearest neighbours of torch_nn: fw[m] is the query patch nearest index patch m, bw[q]
// the index patch nearest query patch q (distances sqrt(2 - 2 q.d + 1e-9) in float32, the first
// on ties, a NaN the nearest). Returns the index patches m with bw[fw[m]] == m, ascending, and
// their partners fw[m].
struct MutualMatches {
  std::vector<int> index, query;
};
MutualMatches mutual_nearest_neighbours(const PatchFeatures& query, const PatchFeatures& index);

// compare_two_ransac's score: -inliers / query_patches of cv::findHomography(index keypoints,
// query keypoints, RANSAC, 16 * stride * 1.5 px); `inliers` gets the count. 0 with at most 3 matches.
double ransac_score(const PatchGrid& grid, int stride, const MutualMatches& matches, int query_patches, int& inliers);
// compare_two_spatial's score, in float64 as numpy computes it; 0 without matches.
double spatial_score(const PatchGrid& grid, const MutualMatches& matches, int query_patches);

// normalise_func over a query's candidates: raw[c * sizes + p] of `sizes` patch sizes; returns one
// weighted z-score per candidate (a patch size of standard deviation 0 contributes 0).
std::vector<double> normalised_scores(std::span<const double> raw, int sizes, std::span<const double> weights);

// numpy's pairwise summation (add.reduce of float64), so that sums round as the official code's.
double numpy_sum(const double* values, std::size_t n, std::size_t stride = 1);

// IndexFlatL2's search: for each query row the k nearest index rows by squared L2 (in float32),
// ascending, ties by index row.
struct NearestRows {
  std::vector<int> rows;  // queries * k
  std::vector<float> l2sq;
};
NearestRows nearest_l2(const float* queries, int query_count, const float* index, int index_count, int dim, int k);

}  // namespace fmloc
