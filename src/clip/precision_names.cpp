// The names of the engine precisions, apart from the engine: the map layer records them, and the
// fuzz targets link the map store without oneDNN.
#include "fmloc/clip.hpp"

namespace fmloc {

std::string_view precision_name(Precision precision) { return precision == Precision::Bf16 ? "bf16" : "fp32"; }

std::optional<Precision> precision_from_name(std::string_view name) {
  if (name == "fp32") return Precision::Fp32;
  if (name == "bf16") return Precision::Bf16;
  return std::nullopt;
}

}  // namespace fmloc
