#pragma once
// A camera pose: camera-to-world, metres, Hamilton quaternion stored x, y, z, w.
#include <array>

#include "fmloc/export.hpp"

namespace fmloc {

struct FMLOC_API Pose {
  std::array<double, 3> t;  // camera position in the world, metres
  std::array<double, 4> q;  // camera-to-world rotation: x, y, z, w, unit norm
  bool operator==(const Pose&) const = default;
};

}  // namespace fmloc
