#pragma once
// Element-wise math for the transformer, written branch-free so that GCC vectorises the loops that
// call it (std::exp and std::erf would be scalar calls, a large share of an image encode).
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

// erf(x) with an absolute error below 5e-7 (Abramowitz & Stegun 7.1.26, 1.5e-7, plus float rounding):
// a thousand times below what separates GELU from its tanh approximation.
inline float erf(float x) {
  const float a = std::fabs(x);
  const float t = 1.0f / (1.0f + 0.3275911f * a);
  float p = 1.061405429f;
  p = p * t - 1.453152027f;
  p = p * t + 1.421413741f;
  p = p * t - 0.284496736f;
  p = p * t + 0.254829592f;
  const float y = 1.0f - p * t * vmath::exp(-a * a);
  return std::copysign(y, x);
}

inline float quick_gelu(float x) { return x / (1.0f + vmath::exp(-1.702f * x)); }

inline float gelu(float x) { return 0.5f * x * (1.0f + vmath::erf(x * 0.70710678118654752f)); }

inline float gelu_tanh(float x) {
  const float y = 0.7978845608028654f * (x + 0.044715f * x * x * x);
  const float tanh_y = 1.0f - 2.0f / (vmath::exp(2.0f * y) + 1.0f);
  return 0.5f * x * (1.0f + tanh_y);
}

}  // namespace fmloc::vmath
