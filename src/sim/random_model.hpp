#pragma once
// Writes a CLIP model folder (Hugging Face layout: config.json, model.safetensors in F16,
// preprocessor_config.json) with random weights of any geometry, so that benchmarks and tests run
// the loader and the forward pass users run, without pretrained weights.
#include <cstdint>
#include <filesystem>

#include "fmloc/clip.hpp"

namespace fmloc {

// ViT-B/32: image 224, patch 32, width 768, 12 layers, 12 heads; text width 512, 12 layers, 8 heads; embed 512.
ClipGeometry vit_b32_geometry();

void write_random_clip_model(const std::filesystem::path& dir, const ClipGeometry& geometry, std::uint64_t seed);

}  // namespace fmloc
