#pragma once
// Element-wise math for attention's softmax, written branch-free so that GCC vectorises the loops
// that call it (std::exp would be a scalar call).
#include <cmath>
#include <cstdint>
#include <cstring>

namespace fmloc::vmath {

// e^x with a relative error below 2e-7 (Cephes' expf polynomial after reduction by ln 2).
inline float exp(float x) {
  x = std::fmin(std::fmax(x, -87.0f), 88.0f);
  const float n = std::floor(x * 1.44269504088896341f + 0.5f);
  const float r = x - n * 0.693359375f + n * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const std::int32_t bits = (static_cast<std::int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace fmloc::vmath
