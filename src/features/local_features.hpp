#pragma once
// The weight-free local-feature score S_pat of the joint mode (paper, section IV-D): OpenCV ORB
// keypoints, ratio-test matching and RANSAC geometric verification, the score being the number of
// inliers. A map stores each reference image's features once (serialize_local_features), so a
// query costs one extraction and one local_feature_score per candidate.
//
// OpenCV threading: the first extraction or score calls cv::setNumThreads(1) for the whole
// process. fmloc parallelises over images with OpenMP, and Debian's OpenCV would otherwise run
// every resize and pyramid on its own TBB pool beside ours, oversubscribing the cores.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "image/image.hpp"

namespace fmloc {

struct LocalFeatureOptions {
  // ORB's nfeatures. 1000 at 640 px keeps a few hundred keypoints in common between a photo and a
  // 60% crop of it, while scoring 1000 against 1000 keypoints stays under half a millisecond.
  int max_keypoints = 1000;
  // The image is resized (up or down, aspect kept) so that its longer side has this many pixels
  // before detection, so small and large images give comparable keypoint counts. 640 is the
  // Patch-NetVLAD evaluation size and keeps detail a 1000-keypoint budget can use.
  int image_side = 640;
  // Lowe's ratio test: a match is kept when its Hamming distance is below ratio times the second
  // nearest one. Lowe's 0.8.
  double ratio = 0.8;
  // RANSAC's reprojection threshold in pixels of the resized images: ORB keypoints are located to
  // about a pixel at the finest of its 8 pyramid levels (scale 1.2) and to ~3.6 px at the coarsest.
  double ransac_threshold_px = 5.0;
  // Below this many inliers the score is 0: RANSAC fits a homography to a handful of chance matches
  // between unrelated photos, at most 9 inliers between the tests' photos and their transforms,
  // while a 60% crop of a 128-pixel photo still keeps 50.
  int min_inliers = 15;
  // Keep only mutual nearest neighbours (the reference keypoint's nearest query keypoint is the
  // query keypoint too). It removes many-to-one matches on repeated texture before RANSAC and cuts
  // the chance inliers of unrelated photos from over 30 to under 10.
  bool mutual_check = true;
};

// A short stable text naming the extractor and every option, e.g.
// "orb-v1 keypoints=1000 side=640 ratio=0.8 ransac=5 min-inliers=15 mutual=1"; a map stores it so
// that features made with different settings are never compared.
std::string local_feature_identity(const LocalFeatureOptions& options);

struct LocalFeatures {
  int width = 0, height = 0;              // of the resized image the keypoints are in
  std::vector<float> points;              // x0, y0, x1, y1, ...: keypoint positions
  std::vector<std::uint8_t> descriptors;  // 32 bytes per keypoint (ORB), in the same order

  int size() const { return static_cast<int>(points.size() / 2); }
  bool operator==(const LocalFeatures&) const = default;
};

inline constexpr int kOrbDescriptorBytes = 32;

// ORB keypoints and descriptors of the image in 8-bit gray (L as is, LA without alpha, the other
// modes through Pillow's convert("RGB") and then OpenCV's RGB to gray), resized to image_side and
// histogram-equalised. A resized image too narrow for ORB's 31-pixel border has no keypoints.
// Deterministic.
// Throws fmloc::Error for options out of range.
LocalFeatures extract_local_features(const Image& image, const LocalFeatureOptions& options);
// The same for a JPEG or PNG file (decode_image_file); errors name the file.
LocalFeatures extract_local_features(const std::filesystem::path& image_file,
                                     const LocalFeatureOptions& options);

// S_pat of two images: nearest neighbours by Hamming distance (query to reference), kept when they
// pass Lowe's ratio test (and the mutual check), then a homography fitted with RANSAC, as
// Patch-NetVLAD verifies its matches with cv::findHomography; the score is the number of RANSAC
// inliers, 0 when that is below min_inliers or when there are fewer matches than that. The RANSAC
// is OpenCV's USAC (cv::USAC_DEFAULT: LO-RANSAC with SPRT model verification), some 30 times faster
// than cv::RANSAC on unrelated pairs, which make up most candidates. It seeds its RNG with a
// constant on every call, so the score is the same for the same inputs in any thread and in any
// order of calls. Safe to call from several threads at once.
int local_feature_score(const LocalFeatures& query, const LocalFeatures& reference,
                        const LocalFeatureOptions& options);

// The matches local_feature_score verifies, before RANSAC: for geometry of another model (the
// essential matrix of fmloc align). query[k] and reference[k] are the positions (x, y, in the
// resized images) of match k. Safe to call from several threads at once.
struct FeatureMatches {
  std::vector<std::array<float, 2>> query, reference;
};
FeatureMatches match_local_features(const LocalFeatures& query, const LocalFeatures& reference,
                                    const LocalFeatureOptions& options);

// The map file's form of the features, little-endian: "FMLF", u32 version (1), u32 width,
// u32 height, u32 keypoint count, then count x (f32 x, f32 y), then count x 32 descriptor bytes.
std::string serialize_local_features(const LocalFeatures& features);
// Its parser: checks the magic, version, every length and that each point is a finite position
// inside the image; throws fmloc::Error starting with `source` for anything else.
LocalFeatures parse_local_features(std::string_view bytes, const std::string& source);

}  // namespace fmloc
