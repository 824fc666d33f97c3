#pragma once
// The shape of a CLIP model, as read from its config files. Nothing here is a constant of one
// checkpoint: every size comes from config.json or open_clip_config.json.
#include <array>
#include <string>

#include "fmloc/export.hpp"
#include "fmloc/image.hpp"

namespace fmloc {

enum class Activation {
  QuickGelu,  // x * sigmoid(1.702 x): openai's models ("quick_gelu")
  Gelu,       // exact erf GELU: LAION's OpenCLIP models ("gelu")
  GeluTanh,   // the tanh approximation ("gelu_new", "gelu_pytorch_tanh")
};

// The name Hugging Face configs use for it (hidden_act).
FMLOC_API std::string activation_name(Activation activation);

struct FMLOC_API TowerGeometry {
  int width = 0;       // hidden size
  int layers = 0;
  int heads = 0;
  int mlp_hidden = 0;  // intermediate size
  Activation activation = Activation::QuickGelu;
  float layer_norm_eps = 1e-5f;

  int head_dim() const { return width / heads; }
};

struct FMLOC_API ClipGeometry {
  int image_size = 0;
  int patch_size = 0;
  TowerGeometry vision;
  int context_length = 0;
  int vocab_size = 0;
  TowerGeometry text;
  int embed_dim = 0;  // projection dimension shared by both towers

  int grid() const { return image_size / patch_size; }
  int image_tokens() const { return grid() * grid() + 1; }  // patches plus the class token
};

}  // namespace fmloc
