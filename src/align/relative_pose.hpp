#pragma once
// The image step of fmloc align: a pair's relative pose from the essential matrix of its ORB
// matches, and pairs found by local-feature inliers. Features are extracted once per image.
#include <optional>

#include "features/local_features.hpp"
#include "fmloc/align.hpp"
#include "image/image.hpp"

namespace fmloc {

// An image's ORB features (the joint mode's settings) and the factors from their resized image's
// pixels back to the stored image's, where the intrinsics are.
struct ViewFeatures {
  LocalFeatures features;
  double pixels_per_feature_x = 1, pixels_per_feature_y = 1;
};
ViewFeatures view_features(const Image& image);

// Throws fmloc::Error naming AlignOptions::intrinsics unless fx, fy > 0 and every value is finite.
void check_intrinsics(const CameraIntrinsics& intrinsics);

std::optional<RelativePoseEstimate> relative_pose(const ViewFeatures& query, const ViewFeatures& reference,
                                                  const CameraIntrinsics& intrinsics, int min_inliers);

}  // namespace fmloc
