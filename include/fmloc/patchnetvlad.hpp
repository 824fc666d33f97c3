#pragma once
// NetVLAD and Patch-NetVLAD (Hausler et al., CVPR 2021) as the official code runs them
// (github.com/QVPR/Patch-NetVLAD): its checkpoints loaded unchanged, its .ini configurations, its
// features (feature_extract.py) and its reranking (feature_match.py), exact to its outputs.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/image.hpp"
#include "fmloc/core.hpp"

namespace fmloc {

enum class PatchMatcher { ransac, spatial_approximator };  // the .ini's "RANSAC", "spatialApproximator"

// What the official .ini files configure (keys case-insensitive, as configparser reads them).
struct FMLOC_API PatchNetVladConfig {
  // [feature_extract] imageresizew/h: the network's input size; 0 keeps the image's own.
  int resize_width = 640, resize_height = 480;
  // [feature_match] imageresizew/h: only the keypoint grid of the matcher, int(H / 16) cells.
  int match_resize_width = 640, match_resize_height = 480;
  PatchMatcher matcher = PatchMatcher::ransac;  // [feature_match] matcher
  std::vector<double> patch_weights = {0.45, 0.15, 0.4};  // [feature_match] patchweights2use
  std::vector<int> recall_ns = {1, 5, 10, 20, 50, 100};  // [feature_match] n_values_all; max: candidates
  std::string pooling = "patchnetvlad";                   // [global_params] pooling
  int num_pcs = 4096;                                     // [global_params] num_pcs
  std::vector<int> patch_sizes = {2, 5, 8};               // [global_params] patch_sizes
  std::vector<int> strides = {1, 1, 1};                   // [global_params] strides

  int candidates() const;  // the largest of recall_ns: how many NetVLAD candidates are reranked
  void check() const;      // throws fmloc::Error for sizes that disagree or are out of range
  bool operator==(const PatchNetVladConfig&) const = default;
};

// The official performance.ini, speed.ini and storage.ini.
FMLOC_API PatchNetVladConfig patchnetvlad_preset(std::string_view name);
// An official-style .ini file; throws fmloc::Error naming the file, section and key.
FMLOC_API PatchNetVladConfig read_patchnetvlad_config(const std::filesystem::path& file);
// "performance", "speed", "storage", or the path of an .ini file (--patchnetvlad-config).
FMLOC_API PatchNetVladConfig patchnetvlad_config(const std::string& preset_or_file);

// The images of --images DIR_OR_LIST: a folder lists its top-level files with the extensions
// gen_image_file_list.py accepts, in natural order; a text file lists paths one per line, relative
// to the current directory as dataset_file_path takes them. Two images with the same stem (the
// official code's feature file names) are an error.
FMLOC_API std::vector<std::filesystem::path> patchnetvlad_image_list(const std::filesystem::path& folder_or_list);

// ---- Feature extraction: feature_extract.py ----------------------------------------------------

struct FMLOC_API PatchNetVladExtractOptions {
  int threads = 0;                            // compute threads; 0: all cores
  std::uint64_t max_image_pixels = 89478485;  // larger images are refused (Pillow's MAX_IMAGE_PIXELS)

  void check() const;  // throws fmloc::Error naming the field (its table's checks)
};

// One image's features as feature_extract.py computes them, unit-norm vectors of num_pcs floats.
struct FMLOC_API PatchNetVladFeatures {
  std::vector<float> global;  // [num_pcs]
  // Per patch size of the configuration, in its order: [num_pcs, patches] row-major (the
  // patchfeats file's layout); column p is the patch i * wout + j of the conv5_3 grid.
  std::vector<std::vector<float>> patches;
};

// A Patch-NetVLAD model (VGG16, PatchNetVLAD pooling, WPCA) loaded from an official checkpoint.
// Calls from several threads take turns; each runs on options.threads.
class FMLOC_API PatchNetVladExtractor {
 public:
  // Throws fmloc::Error naming the file for a checkpoint that is not such a model, or whose PCA
  // dimension is not config.num_pcs.
  PatchNetVladExtractor(const std::filesystem::path& checkpoint, const PatchNetVladConfig& config,
                        const PatchNetVladExtractOptions& options = {});
  ~PatchNetVladExtractor();
  PatchNetVladExtractor(PatchNetVladExtractor&&) noexcept;
  PatchNetVladExtractor& operator=(PatchNetVladExtractor&&) noexcept;

  const PatchNetVladConfig& config() const;
  // Resized to the configuration's size, as the official loader does. Patch features only for
  // the "patchnetvlad" pooling; "netvlad" gives the global one alone.
  PatchNetVladFeatures extract(const ImageInput& image) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes into `out` (created if missing) what feature_extract.py writes for these images:
// globalfeats.npy, float32 [images, num_pcs] in their order, and patchfeats_psize{P}_{stem}.npy,
// float32 [num_pcs, patches], per image and patch size. Reports each image written as Progress::Step::Describe.
FMLOC_API void write_patchnetvlad_features(const PatchNetVladExtractor& extractor, const std::vector<std::filesystem::path>& images,
                                 const std::filesystem::path& out, const ProgressCallback& progress = {});

// ---- Matching: feature_match.py's reranking ------------------------------------------------------
// NetVLAD retrieval (exact squared L2 over the global descriptors, nearest first, ties by index row,
// as faiss IndexFlatL2 orders them), then per patch size the mutual nearest neighbours of the patch
// descriptors (distances sqrt(2 - 2 q.d + 1e-9) in float32, the first index on ties, as torch_nn),
// scored by the configured matcher: RANSAC (cv::findHomography, threshold 24 px per stride;
// -inliers / query patches, 0 with at most 3 mutuals or a failed estimate) or spatialApproximator.
// A query's candidates are reranked by normalise_func's weighted z-scores (lower is better); a
// patch size whose scores are equal for every candidate (standard deviation 0, where the official
// code divides by zero and gets NaN) contributes 0 for that query. Ties keep the NetVLAD order.
//
//   const auto config = fmloc::patchnetvlad_config("performance");
//   const auto matches = fmloc::match_patchnetvlad(config, queries, index, "query_feats", "index_feats");
//   fmloc::write_patchnetvlad_matches("results", config, queries, index, matches);

// One image's descriptors of one patch size, as patchfeats_psize{P}_{stem}.npy holds them: float32,
// `dim` rows of `patches` columns, column p the patch i * Wout + j.
struct FMLOC_API PatchFeatures {
  const float* data = nullptr;
  int dim = 0, patches = 0;
};

// One candidate's scores, per patch size of the configuration.
struct FMLOC_API PatchNetVladScore {
  std::vector<int> mutuals;  // mutual nearest neighbours
  std::vector<int> inliers;  // RANSAC's inliers (0 where it did not run); empty for spatialApproximator
  std::vector<double> raw;   // the matcher's score (lower is better), normalise_func's input
  double weighted = 0;       // sum of patch_weights[p] * raw[p]
  double normalized = 0;     // normalise_func's weighted z-score among the query's candidates
};

// Scores a query against its candidates: `query` holds one PatchFeatures per patch size, in the
// configuration's order; `candidates` those of each candidate in turn (candidate c, patch size p at
// c * patch_sizes + p). Returns one score per candidate, normalized among them. Throws fmloc::Error
// for features whose dimension or patch count does not fit the configuration's keypoint grid.
FMLOC_API std::vector<PatchNetVladScore> score_patchnetvlad_candidates(const PatchNetVladConfig& config,
                                                             std::span<const PatchFeatures> query,
                                                             std::span<const PatchFeatures> candidates, int threads = 0);
// The candidates' positions, best first: ascending normalized score, ties by position.
FMLOC_API std::vector<int> patchnetvlad_order(std::span<const PatchNetVladScore> scores);

struct FMLOC_API PatchNetVladMatchOptions {
  int threads = 0;  // 0: all cores
  // Reports each query matched (Progress::Step::Verify); false stops with fmloc::Cancelled.
  ProgressCallback on_progress;
};

struct FMLOC_API PatchNetVladQueryMatch {
  std::vector<int> netvlad;          // index rows, nearest first: min(index images, candidates())
  std::vector<float> netvlad_l2sq;   // their squared L2 distances
  std::vector<PatchNetVladScore> scores;  // per candidate, in NetVLAD order
  std::vector<int> reranked;         // index rows, best first
};

// feature_match.py on the features feature_extract.py (or fmloc patchnetvlad extract) wrote into
// the two folders: globalfeats.npy and patchfeats_psize{P}_{stem}.npy. Throws fmloc::Error naming
// the file for a missing or malformed one.
FMLOC_API std::vector<PatchNetVladQueryMatch> match_patchnetvlad(const PatchNetVladConfig& config,
                                                       std::span<const std::filesystem::path> query_images,
                                                       std::span<const std::filesystem::path> index_images,
                                                       const std::filesystem::path& query_features,
                                                       const std::filesystem::path& index_features,
                                                       const PatchNetVladMatchOptions& options = {});
// Writes out/NetVLAD_predictions.txt and out/PatchNetVLAD_predictions.txt as feature_match.py's
// write_kapture_output does, and out/PatchNetVLAD_scores.csv (docs/formats.md); creates `out`.
FMLOC_API void write_patchnetvlad_matches(const std::filesystem::path& out, const PatchNetVladConfig& config,
                                std::span<const std::filesystem::path> query_images,
                                std::span<const std::filesystem::path> index_images,
                                std::span<const PatchNetVladQueryMatch> matches);

}  // namespace fmloc
