#pragma once
// Rotations of the alignment as OpenCV matrices: to and from the poses' quaternions, the angle
// between two, and the nearest rotation to a matrix (for chordal means).
#include <array>

#include <opencv2/core.hpp>

namespace fmloc {

cv::Matx33d rotation_of(const std::array<double, 4>& q);  // Hamilton x, y, z, w, unit norm
std::array<double, 4> quaternion_of(const cv::Matx33d& rotation);  // w >= 0
double angle_deg(const cv::Matx33d& a, const cv::Matx33d& b);
// The nearest rotation to m (Frobenius): U diag(1, 1, det(U Vᵀ)) Vᵀ.
cv::Matx33d nearest_rotation(const cv::Matx33d& m);

}  // namespace fmloc
