#pragma once
// NetVLAD and Patch-NetVLAD (Hausler et al., CVPR 2021) as the official code runs them
// (github.com/QVPR/Patch-NetVLAD): its checkpoints loaded unchanged, its .ini configurations, its
// features (feature_extract.py) and its reranking (feature_match.py), exact to its outputs.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

enum class PatchMatcher { ransac, spatial_approximator };  // the .ini's "RANSAC", "spatialApproximator"

// What the official .ini files configure (keys case-insensitive, as configparser reads them).
struct PatchNetVladConfig {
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
PatchNetVladConfig patchnetvlad_preset(std::string_view name);
// An official-style .ini file; throws fmloc::Error naming the file, section and key.
PatchNetVladConfig read_patchnetvlad_config(const std::filesystem::path& file);
// "performance", "speed", "storage", or the path of an .ini file (--patchnetvlad-config).
PatchNetVladConfig patchnetvlad_config(const std::string& preset_or_file);

// The images of --images DIR_OR_LIST: a folder lists its top-level files with the extensions
// gen_image_file_list.py accepts, in natural order; a text file lists paths one per line, relative
// to the current directory as dataset_file_path takes them. Two images with the same stem (the
// official code's feature file names) are an error.
std::vector<std::filesystem::path> patchnetvlad_image_list(const std::filesystem::path& folder_or_list);

}  // namespace fmloc
