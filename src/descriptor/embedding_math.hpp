#pragma once
// Dot products and unit vectors of embeddings, accumulated in double so that a comparison of two
// candidates does not depend on float rounding.
#include <cmath>
#include <span>
#include <vector>

namespace fmloc {

inline double dot(std::span<const float> a, std::span<const float> b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += double(a[i]) * b[i];
  return sum;
}

// v / |v|; the zero vector stays zero.
inline std::vector<float> unit_vector(std::span<const float> v) {
  const double norm = std::sqrt(dot(v, v));
  std::vector<float> out(v.begin(), v.end());
  if (norm > 0)
    for (float& x : out) x = static_cast<float>(x / norm);
  return out;
}

}  // namespace fmloc
