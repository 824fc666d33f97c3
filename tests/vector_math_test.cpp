#include "clip/vector_math.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace fmloc {
namespace {

TEST(VectorMath, ExpIsAccurateOverTheRangeSoftmaxAndGeluUse) {
  double worst = 0;
  for (float x = -87.0f; x <= 88.0f; x += 0.0137f) {
    const double ref = std::exp(static_cast<double>(x));
    worst = std::max(worst, std::abs(vmath::exp(x) - ref) / ref);
  }
  EXPECT_LT(worst, 3e-7);
  EXPECT_EQ(vmath::exp(-1000.0f), vmath::exp(-87.0f));  // clamped, never inf or NaN
  EXPECT_TRUE(std::isfinite(vmath::exp(1000.0f)));
}

TEST(VectorMath, ErfMatchesTheLibrary) {
  double worst = 0;
  for (float x = -8.0f; x <= 8.0f; x += 0.0011f) worst = std::max(worst, std::abs(vmath::erf(x) - std::erf(double(x))));
  EXPECT_LT(worst, 5e-7);
}

TEST(VectorMath, ActivationsMatchTheirDefinitions) {
  for (float x = -10.0f; x <= 10.0f; x += 0.01f) {
    const double xd = x;
    EXPECT_NEAR(vmath::quick_gelu(x), xd / (1 + std::exp(-1.702 * xd)), 2e-6 * (1 + std::abs(xd)));
    EXPECT_NEAR(vmath::gelu(x), 0.5 * xd * (1 + std::erf(xd / std::sqrt(2.0))), 2e-6 * (1 + std::abs(xd)));
    EXPECT_NEAR(vmath::gelu_tanh(x), 0.5 * xd * (1 + std::tanh(0.7978845608028654 * (xd + 0.044715 * xd * xd * xd))),
                2e-6 * (1 + std::abs(xd)));
  }
  // The two GELUs differ by at most 0.0203 near x = -2.27 (README of the test data): both must be right.
  EXPECT_NEAR(vmath::gelu(-2.27f) - vmath::quick_gelu(-2.27f), 0.0203, 5e-4);
}

}  // namespace
}  // namespace fmloc
