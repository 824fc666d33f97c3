#pragma once
// Reads a model's geometry and image normalisation from the config files of the two layouts fmloc
// loads: Hugging Face (config.json, preprocessor_config.json) and OpenCLIP (open_clip_config.json,
// flat or as the hub writes it). Missing keys take the libraries' defaults; wrong values are errors.
#include <filesystem>
#include <optional>

#include "fmloc/clip.hpp"

namespace fmloc {

// The largest geometry fmloc loads (configs past it are refused naming the file): far above the
// largest real checkpoints (ViT-L/14@336: image 336, width 1024 x 24; OpenCLIP ViT-bigG/14: width
// 1664 x 48, text 1280 x 32), and small enough that no size computed from them overflows.
inline constexpr int kMaxClipImageSize = 1024;
inline constexpr int kMaxClipPatches = 4096;  // per image: a 64 x 64 grid
inline constexpr int kMaxClipWidth = 8192;
inline constexpr int kMaxClipMlpWidth = 65536;
inline constexpr int kMaxClipLayers = 128;
inline constexpr int kMaxClipContext = 1024;
inline constexpr int kMaxClipVocabulary = 1000000;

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
