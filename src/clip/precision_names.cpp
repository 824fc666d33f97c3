// The names of the engine's precisions and weight layouts, apart from the engine: the map layer records them, and the
// fuzz targets link the map store without oneDNN.
#include <fmt/format.h>

#include "fmloc/clip.hpp"
#include "fmloc/error.hpp"

namespace fmloc {

std::string_view precision_name(Precision precision) { return precision == Precision::Bf16 ? "bf16" : "fp32"; }

std::optional<Precision> precision_from_name(std::string_view name) {
  if (name == "fp32") return Precision::Fp32;
  if (name == "bf16") return Precision::Bf16;
  return std::nullopt;
}

Precision parse_precision(std::string_view name) {
  if (const auto precision = precision_from_name(name)) return *precision;
  throw Error(fmt::format("'{}' is not a precision (fp32 or bf16)", name));
}

std::string_view weight_layout_name(WeightLayout layout) {
  switch (layout) {
    case WeightLayout::Auto: return "auto";
    case WeightLayout::HuggingFace: return "hf";
    case WeightLayout::OpenClip: return "open_clip";
  }
  return "?";
}

WeightLayout parse_weight_layout(std::string_view name) {
  for (const WeightLayout layout : {WeightLayout::Auto, WeightLayout::HuggingFace, WeightLayout::OpenClip})
    if (name == weight_layout_name(layout)) return layout;
  throw Error(fmt::format("'{}' is not a weight layout (auto, hf or open_clip)", name));
}

}  // namespace fmloc
