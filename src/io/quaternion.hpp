#pragma once
// Hamilton quaternions stored x, y, z, w (fmloc/core.hpp), for converting other tools' poses and
// measuring rotation errors without a matrix library.
#include <array>
#include <cmath>
#include <numbers>

namespace fmloc {

using Quaternion = std::array<double, 4>;  // x, y, z, w

inline Quaternion conjugate(const Quaternion& q) { return {-q[0], -q[1], -q[2], q[3]}; }

inline Quaternion multiply(const Quaternion& a, const Quaternion& b) {
  return {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1], a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
          a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3], a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
}

// v rotated by the unit quaternion q: q v q*.
inline std::array<double, 3> rotate(const Quaternion& q, const std::array<double, 3>& v) {
  const Quaternion r = multiply(multiply(q, {v[0], v[1], v[2], 0}), conjugate(q));
  return {r[0], r[1], r[2]};
}

// The angle of the rotation from a to b in degrees, in [0, 180]; neither needs unit norm. atan2
// keeps small angles exact where acos of a dot product near 1 would round them away.
inline double angle_between_deg(const Quaternion& a, const Quaternion& b) {
  const Quaternion d = multiply(conjugate(a), b);
  return 2 * std::atan2(std::hypot(d[0], d[1], d[2]), std::abs(d[3])) * 180 / std::numbers::pi;
}

}  // namespace fmloc
