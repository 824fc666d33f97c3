#include "align/relative_pose.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <span>
#include <vector>

#include "align/rotations.hpp"
#include "fmloc/core.hpp"
#include "image/decode.hpp"
#include "image/image_input.hpp"
#include "io/parallel.hpp"

namespace fmloc {
namespace {

// RANSAC's threshold on the Sampson distance, in pixels of the 640-pixel feature images: ORB
// places keypoints to about a pixel at its finest levels (its coarse levels' matches, up to ~3.6 px
// off, then count as outliers, which costs inliers, not accuracy).
constexpr double kEssentialThresholdFeaturePx = 1.0;
constexpr double kEssentialConfidence = 0.999;
constexpr int kEssentialIterations = 2000;

// task(0) ... task(count - 1) on the threads, a few per thread at a time with a report to
// options.on_progress after each few (all at once without a callback); the callback's false stops
// the work with fmloc::Cancelled, unless it came with the last report of the last step.
template <typename Task>
void parallel_with_progress(int count, Progress::Step step, const char* what, bool last_step,
                            const AlignOptions& options, const Task& task) {
  const auto start = std::chrono::steady_clock::now();
  const int piece = options.on_progress ? std::max(1, omp_get_max_threads()) : std::max(1, count);
  for (int first = 0; first < count; first += piece) {
    const int n = std::min(piece, count - first);
    parallel_for(n, [&](int i) { task(first + i); });
    if (!options.on_progress) continue;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int done = first + n;
    if (!options.on_progress(Progress{step, done, count, done, seconds}) && (done < count || !last_step))
      throw Cancelled(fmt::format("align: the pair search stopped after {} of {} {}", done, count, what));
  }
}

}  // namespace

ViewFeatures view_features(const Image& image) {
  ViewFeatures view{extract_local_features(image, LocalFeatureOptions{}), 1, 1};
  if (view.features.width > 0 && view.features.height > 0) {
    view.pixels_per_feature_x = double(image.width) / view.features.width;
    view.pixels_per_feature_y = double(image.height) / view.features.height;
  }
  return view;
}

void check_intrinsics(const CameraIntrinsics& k) {
  if (!(k.fx > 0 && k.fy > 0 && std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) &&
        std::isfinite(k.cy)))
    throw Error(fmt::format("AlignOptions::intrinsics must be fx,fy,cx,cy with fx, fy > 0, not {},{},{},{}", k.fx, k.fy,
                            k.cx, k.cy));
}

std::optional<RelativePoseEstimate> relative_pose(const ViewFeatures& query, const ViewFeatures& reference,
                                                  const CameraIntrinsics& intrinsics, int min_inliers) {
  check_intrinsics(intrinsics);
  const FeatureMatches matches = match_local_features(query.features, reference.features, LocalFeatureOptions{});
  constexpr int kFivePoint = 5;
  if (int(matches.query.size()) < std::max(min_inliers, kFivePoint)) return std::nullopt;
  const auto pixels = [](const std::vector<std::array<float, 2>>& points, const ViewFeatures& view) {
    std::vector<cv::Point2d> out;
    out.reserve(points.size());
    for (const auto& p : points) out.emplace_back(p[0] * view.pixels_per_feature_x, p[1] * view.pixels_per_feature_y);
    return out;
  };
  const std::vector<cv::Point2d> from = pixels(matches.query, query), to = pixels(matches.reference, reference);
  const cv::Matx33d camera(intrinsics.fx, 0, intrinsics.cx, 0, intrinsics.fy, intrinsics.cy, 0, 0, 1);
  // The threshold in the stored images' pixels (the query's scale; both come from one camera).
  const double threshold = kEssentialThresholdFeaturePx * std::max(query.pixels_per_feature_x, query.pixels_per_feature_y);
  cv::Mat mask;
  const cv::Mat essential =
      cv::findEssentialMat(from, to, camera, cv::USAC_ACCURATE, kEssentialConfidence, threshold, kEssentialIterations, mask);
  if (essential.rows != 3 || essential.cols != 3) return std::nullopt;  // none, or several solutions stacked
  cv::Matx33d r;
  cv::Vec3d t;
  const int inliers = cv::recoverPose(essential, from, to, camera, r, t, mask);
  if (inliers < min_inliers) return std::nullopt;
  // recoverPose's R, t move points from the query camera's frame into the reference camera's:
  // the query camera's pose in the reference camera's frame, the translation of unit length.
  return RelativePoseEstimate{{{t[0], t[1], t[2]}, quaternion_of(r)}, inliers};
}

std::optional<RelativePoseEstimate> estimate_relative_pose(const ImageInput& query, const ImageInput& reference,
                                                           const CameraIntrinsics& intrinsics, int min_inliers) {
  check_intrinsics(intrinsics);
  return relative_pose(view_features(decode_input(query, kDefaultMaxImagePixels)),
                       view_features(decode_input(reference, kDefaultMaxImagePixels)), intrinsics, min_inliers);
}

std::vector<AlignPair> find_align_pairs(const Sequence& reference, const Sequence& query, const AlignOptions& options) {
  if (options.query_stride < 1)
    throw Error(fmt::format("AlignOptions::query_stride must be at least 1, not {}", options.query_stride));
  if (options.min_inliers < 1)
    throw Error(fmt::format("AlignOptions::min_inliers must be at least 1, not {}", options.min_inliers));
  std::vector<const Frame*> queries;
  for (std::size_t i = 0; i < query.frames.size(); i += std::size_t(options.query_stride)) queries.push_back(&query.frames[i]);
  std::vector<const Frame*> references;
  for (const Frame& f : reference.frames) references.push_back(&f);
  // The references' features, then the queries'.
  std::vector<const Frame*> images = references;
  images.insert(images.end(), queries.begin(), queries.end());
  std::vector<LocalFeatures> features(images.size());
  parallel_with_progress(int(images.size()), Progress::Step::LocalFeatures, "images (their features)", false, options, [&](int i) {
    features[i] = extract_local_features(decode_image_file(images[i]->image), LocalFeatureOptions{});
  });
  const std::span<const LocalFeatures> reference_features(features.data(), references.size()),
      query_features(features.data() + references.size(), queries.size());
  // Each query's best reference: the most inliers, the first of equals.
  std::vector<int> best(queries.size(), -1), best_inliers(queries.size(), 0);
  parallel_with_progress(int(queries.size()), Progress::Step::Verify, "query images (each against every reference)", true,
                         options, [&](int i) {
    for (std::size_t j = 0; j < references.size(); ++j) {
      const int inliers = local_feature_score(query_features[i], reference_features[j], LocalFeatureOptions{});
      if (inliers > best_inliers[i]) {
        best_inliers[i] = inliers;
        best[i] = int(j);
      }
    }
  });
  std::vector<AlignPair> pairs;
  for (std::size_t i = 0; i < queries.size(); ++i)
    if (best[i] >= 0 && best_inliers[i] >= options.min_inliers)
      pairs.push_back({queries[i]->name, references[best[i]]->name, std::nullopt});
  return pairs;
}

}  // namespace fmloc
