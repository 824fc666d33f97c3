#include "clip/vector_math.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace fmloc {
namespace {

TEST(VectorMath, ExpIsAccurateOverTheRangeSoftmaxUses) {
  double worst = 0;
  for (float x = -87.0f; x <= 88.0f; x += 0.0137f) {
    const double ref = std::exp(static_cast<double>(x));
    worst = std::max(worst, std::abs(vmath::exp(x) - ref) / ref);
  }
  EXPECT_LT(worst, 3e-7);
  EXPECT_EQ(vmath::exp(-1000.0f), vmath::exp(-87.0f));  // clamped, never inf or NaN
  EXPECT_TRUE(std::isfinite(vmath::exp(1000.0f)));
}

}  // namespace
}  // namespace fmloc
