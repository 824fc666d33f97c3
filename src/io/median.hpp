#pragma once
// The median of some numbers, the middle two's mean for an even count; NaN for none.
#include <algorithm>
#include <limits>
#include <vector>

namespace fmloc {

inline double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::ranges::sort(values);
  const std::size_t middle = values.size() / 2;
  return values.size() % 2 ? values[middle] : (values[middle - 1] + values[middle]) / 2;
}

}  // namespace fmloc
