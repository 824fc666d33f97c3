#include "clip/profile.hpp"

#include <algorithm>

namespace fmloc {

void ClipProfile::add(std::string_view name, double seconds, double flops, double bytes) {
  auto it = std::find_if(stages.begin(), stages.end(), [&](const ClipStage& s) { return s.name == name; });
  if (it == stages.end()) it = stages.insert(stages.end(), ClipStage{std::string(name)});
  ++it->calls;
  it->seconds += seconds;
  it->flops += flops;
  it->bytes += bytes;
}

std::string Stage::text() const {
  if (rows == 0) return name;
  return std::string(name) + " " + std::to_string(rows) + "x" + std::to_string(out) + "x" + std::to_string(in);
}

}  // namespace fmloc
