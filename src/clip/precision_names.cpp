// The names of the engine's precisions and weight layouts, apart from the engine: the map layer records them, and the
// fuzz targets link the map store without oneDNN.
#include <fmt/format.h>

#include "fmloc/clip.hpp"
#include "fmloc/core.hpp"
#include "io/names.hpp"

namespace fmloc {

std::string_view precision_name(Precision precision) { return precision == Precision::Bf16 ? "bf16" : "fp32"; }

std::optional<Precision> precision_from_name(std::string_view name) {
  if (name == "fp32") return Precision::Fp32;
  if (name == "bf16") return Precision::Bf16;
  return std::nullopt;
}

Precision parse_precision(std::string_view name) {
  return parse_name(name, {Precision::Fp32, Precision::Bf16}, precision_name, "precision");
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
  return parse_name(name, {WeightLayout::Auto, WeightLayout::HuggingFace, WeightLayout::OpenClip}, weight_layout_name,
                    "weight layout");
}

}  // namespace fmloc
