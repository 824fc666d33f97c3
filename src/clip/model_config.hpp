#pragma once
// Reads a model's geometry and image normalisation from the config files of the two layouts fmloc
// loads: Hugging Face (config.json, preprocessor_config.json) and OpenCLIP (open_clip_config.json,
// flat or as the hub writes it). Missing keys take the libraries' defaults; wrong values are errors.
#include <filesystem>
#include <optional>

#include "fmloc/clip_geometry.hpp"

namespace fmloc {

// config.json of a CLIPModel. Keys left out take CLIPTextConfig / CLIPVisionConfig defaults.
ClipGeometry read_hf_config(const std::filesystem::path& config_json);

// preprocessor_config.json: image_mean / image_std, and a check that the crop matches image_size.
ImageNormalization read_hf_preprocessor_config(const std::filesystem::path& path, int image_size);

struct OpenClipConfig {
  ClipGeometry geometry;
  std::optional<ImageNormalization> normalization;  // from preprocess_cfg, when present
};

// open_clip_config.json, either flat (embed_dim, vision_cfg, text_cfg at the top) or the hub layout
// ({"model_cfg": {...}, "preprocess_cfg": {...}}). Activation is QuickGELU only for quick_gelu: true.
OpenClipConfig read_open_clip_config(const std::filesystem::path& path);

}  // namespace fmloc
