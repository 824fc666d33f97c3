#include "clip/model_config.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "fmloc/core.hpp"
#include "io/json.hpp"

namespace fmloc {

std::string activation_name(Activation activation) {
  switch (activation) {
    case Activation::QuickGelu: return "quick_gelu";
    case Activation::Gelu: return "gelu";
    case Activation::GeluTanh: return "gelu_pytorch_tanh";
  }
  return "?";
}

namespace {

using nlohmann::json;

// One JSON object of a config file, with the path to it for messages ("text_config.hidden_size").
class ConfigObject {
 public:
  ConfigObject(const std::filesystem::path& file, const json& object, std::string prefix)
      : file_(file), object_(object), prefix_(std::move(prefix)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw Error(file_.string() + ": " + prefix_ + key + " " + problem);
  }

  bool has(const std::string& key) const { return object_.contains(key) && !object_[key].is_null(); }

  ConfigObject child(const std::string& key) const {
    if (!has(key)) fail(key, "is missing");
    if (!object_[key].is_object()) fail(key, "is not an object");
    return ConfigObject(file_, object_[key], prefix_ + key + ".");
  }

  int positive_int(const std::string& key, std::optional<int> fallback = std::nullopt) const {
    if (!has(key)) {
      if (!fallback) fail(key, "is missing and has no default");
      return *fallback;
    }
    const json& v = object_[key];
    if (!v.is_number_integer() || v.get<long long>() <= 0 || v.get<long long>() > (1 << 24))
      fail(key, "must be a positive integer, found " + json_summary(v));
    return v.get<int>();
  }

  double positive_number(const std::string& key, double fallback) const {
    if (!has(key)) return fallback;
    const json& v = object_[key];
    if (!v.is_number() || !(v.get<double>() > 0)) fail(key, "must be a positive number, found " + json_summary(v));
    return v.get<double>();
  }

  bool boolean(const std::string& key, bool fallback) const {
    if (!has(key)) return fallback;
    if (!object_[key].is_boolean()) fail(key, "must be true or false, found " + json_summary(object_[key]));
    return object_[key].get<bool>();
  }

  std::array<float, 3> triple(const std::string& key, std::array<float, 3> fallback) const {
    if (!has(key)) return fallback;
    const json& v = object_[key];
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
      fail(key, "must be a list of 3 numbers, found " + json_summary(v));
    return {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
  }

  // Options whose non-default values change the architecture into one fmloc does not implement.
  void require_default(const std::string& key, const json& expected) const {
    if (has(key) && object_[key] != expected)
      fail(key, "= " + json_summary(object_[key]) + " is not supported (fmloc implements " + expected.dump() + ")");
  }
  void require_absent(const std::string& key, const std::string& why) const {
    if (has(key)) fail(key, "is not supported: " + why);
  }

  Activation hf_activation(const std::string& key) const {
    if (!has(key)) return Activation::QuickGelu;
    const json& v = object_[key];
    const std::string name = v.is_string() ? v.get<std::string>() : "";
    if (name == "quick_gelu") return Activation::QuickGelu;
    if (name == "gelu") return Activation::Gelu;
    if (name == "gelu_new" || name == "gelu_pytorch_tanh") return Activation::GeluTanh;
    fail(key, "= " + json_summary(v) + " is not supported (quick_gelu, gelu, gelu_new, gelu_pytorch_tanh)");
  }

  const std::filesystem::path& file() const { return file_; }

 private:
  const std::filesystem::path& file_;
  const json& object_;
  std::string prefix_;
};

json parse_json_file(const std::filesystem::path& path) {
  json j = parse_json(read_file(path, kMaxSmallFileBytes), path.string());
  if (!j.is_object()) throw Error(path.string() + ": not a JSON object");
  return j;
}

void check_heads(const ConfigObject& cfg, const std::string& key, const TowerGeometry& t) {
  if (t.width % t.heads != 0)
    cfg.fail(key, "= " + std::to_string(t.heads) + " does not divide the width " + std::to_string(t.width));
}

// The MLP width a ratio gives, refused past the cap before it is rounded to an int.
int mlp_width(const ConfigObject& cfg, int width, double ratio) {
  const double hidden = width * ratio;
  if (!(hidden >= 1 && hidden <= kMaxClipMlpWidth))
    cfg.fail("mlp_ratio", "gives an MLP width of " + std::to_string(hidden) + ", outside 1.." +
                              std::to_string(kMaxClipMlpWidth));
  return static_cast<int>(std::lround(hidden));
}

// The caps every geometry must fit, so that no size fmloc computes from them can overflow: the
// largest real checkpoints (ViT-L/14@336, OpenCLIP ViT-bigG/14) are well inside them.
void check_caps(const std::filesystem::path& file, const ClipGeometry& g) {
  const auto at_most = [&](const char* what, long long value, long long cap) {
    if (value > cap)
      throw Error(file.string() + ": " + what + " " + std::to_string(value) + " is larger than fmloc's limit of " +
                  std::to_string(cap));
  };
  at_most("image size", g.image_size, kMaxClipImageSize);
  at_most("patches per image", static_cast<long long>(g.grid()) * g.grid(), kMaxClipPatches);
  at_most("context length", g.context_length, kMaxClipContext);
  at_most("vocabulary size", g.vocab_size, kMaxClipVocabulary);
  at_most("embedding dimension", g.embed_dim, kMaxClipWidth);
  for (const auto& [name, tower] : {std::pair{"vision", &g.vision}, std::pair{"text", &g.text}}) {
    at_most((std::string(name) + " width").c_str(), tower->width, kMaxClipWidth);
    at_most((std::string(name) + " MLP width").c_str(), tower->mlp_hidden, kMaxClipMlpWidth);
    at_most((std::string(name) + " layers").c_str(), tower->layers, kMaxClipLayers);
  }
}

}  // namespace

ClipGeometry read_hf_config(const std::filesystem::path& path) {
  const json j = parse_json_file(path);
  const ConfigObject root(path, j, "");
  if (root.has("model_type") && j["model_type"] != "clip")
    root.fail("model_type", "= " + json_summary(j["model_type"]) + " is not a CLIP model (expected \"clip\")");
  const ConfigObject text = root.child("text_config"), vision = root.child("vision_config");

  ClipGeometry g;
  // Defaults of transformers' CLIPTextConfig / CLIPVisionConfig.
  g.text.width = text.positive_int("hidden_size", 512);
  g.text.mlp_hidden = text.positive_int("intermediate_size", 2048);
  g.text.layers = text.positive_int("num_hidden_layers", 12);
  g.text.heads = text.positive_int("num_attention_heads", 8);
  g.text.activation = text.hf_activation("hidden_act");
  g.text.layer_norm_eps = static_cast<float>(text.positive_number("layer_norm_eps", 1e-5));
  g.context_length = text.positive_int("max_position_embeddings", 77);
  g.vocab_size = text.positive_int("vocab_size", 49408);
  check_heads(text, "num_attention_heads", g.text);

  g.vision.width = vision.positive_int("hidden_size", 768);
  g.vision.mlp_hidden = vision.positive_int("intermediate_size", 3072);
  g.vision.layers = vision.positive_int("num_hidden_layers", 12);
  g.vision.heads = vision.positive_int("num_attention_heads", 12);
  g.vision.activation = vision.hf_activation("hidden_act");
  g.vision.layer_norm_eps = static_cast<float>(vision.positive_number("layer_norm_eps", 1e-5));
  g.image_size = vision.positive_int("image_size", 224);
  g.patch_size = vision.positive_int("patch_size", 32);
  if (vision.positive_int("num_channels", 3) != 3) vision.fail("num_channels", "must be 3 (RGB)");
  check_heads(vision, "num_attention_heads", g.vision);
  if (g.image_size % g.patch_size != 0)
    vision.fail("patch_size", "= " + std::to_string(g.patch_size) + " does not divide image_size " +
                                  std::to_string(g.image_size));

  g.embed_dim = root.positive_int("projection_dim", 512);
  for (const ConfigObject* tower : {&text, &vision})
    if (tower->has("projection_dim") && tower->positive_int("projection_dim") != g.embed_dim)
      tower->fail("projection_dim", "disagrees with the top-level projection_dim " + std::to_string(g.embed_dim));
  check_caps(path, g);
  return g;
}

ImageNormalization read_hf_preprocessor_config(const std::filesystem::path& path, int image_size) {
  const json j = parse_json_file(path);
  const ConfigObject root(path, j, "");
  ImageNormalization n;
  n.mean = root.triple("image_mean", n.mean);
  n.std = root.triple("image_std", n.std);
  for (float s : n.std)
    if (!(s > 0)) root.fail("image_std", "must be positive");
  if (root.has("crop_size")) {
    const json& c = j["crop_size"];
    const int crop = c.is_object() ? root.child("crop_size").positive_int("height") : root.positive_int("crop_size");
    if (crop != image_size)
      root.fail("crop_size", "= " + std::to_string(crop) + " disagrees with the model's image_size " +
                                 std::to_string(image_size));
  }
  return n;
}

OpenClipConfig read_open_clip_config(const std::filesystem::path& path) {
  const json j = parse_json_file(path);
  const ConfigObject top(path, j, "");
  const bool hub_layout = top.has("model_cfg");
  const ConfigObject model = hub_layout ? top.child("model_cfg") : top;
  const ConfigObject vision = model.child("vision_cfg"), text = model.child("text_cfg");

  vision.require_absent("timm_model_name", "fmloc runs CLIP's own ViT image tower, not timm models");
  text.require_absent("hf_model_name", "fmloc runs CLIP's own text tower, not Hugging Face language models");
  for (const ConfigObject* tower : {&vision, &text}) {
    tower->require_absent("ls_init_value", "fmloc's transformer has no layer scale");
    tower->require_default("attentional_pool", false);
    tower->require_default("no_ln_pre", false);
    tower->require_default("final_ln_after_pool", false);
    tower->require_default("output_tokens", false);
  }
  vision.require_default("pool_type", "tok");
  text.require_default("pool_type", "argmax");
  text.require_default("embed_cls", false);
  text.require_default("proj_bias", false);

  const Activation activation = model.boolean("quick_gelu", false) ? Activation::QuickGelu : Activation::Gelu;
  const float eps = static_cast<float>(model.positive_number("layer_norm_eps", 1e-5));

  ClipGeometry g;
  g.embed_dim = model.positive_int("embed_dim");
  // Defaults of open_clip's CLIPVisionCfg / CLIPTextCfg.
  g.image_size = vision.positive_int("image_size", 224);
  g.patch_size = vision.positive_int("patch_size", 16);
  g.vision.width = vision.positive_int("width", 768);
  g.vision.layers = vision.positive_int("layers", 12);
  const int head_width = vision.positive_int("head_width", 64);
  if (!vision.has("heads") && g.vision.width % head_width != 0)
    vision.fail("head_width", "= " + std::to_string(head_width) + " does not divide the width");
  g.vision.heads = vision.positive_int("heads", g.vision.width / head_width);
  if (g.vision.width / g.vision.heads != head_width && vision.has("head_width") && vision.has("heads"))
    vision.fail("heads", "disagrees with head_width");
  g.vision.mlp_hidden = mlp_width(vision, g.vision.width, vision.positive_number("mlp_ratio", 4.0));
  g.vision.activation = activation;
  g.vision.layer_norm_eps = eps;
  check_heads(vision, "heads", g.vision);
  if (g.image_size % g.patch_size != 0) vision.fail("patch_size", "does not divide image_size");

  g.context_length = text.positive_int("context_length", 77);
  g.vocab_size = text.positive_int("vocab_size", 49408);
  g.text.width = text.positive_int("width", 512);
  g.text.heads = text.positive_int("heads", 8);
  g.text.layers = text.positive_int("layers", 12);
  g.text.mlp_hidden = mlp_width(text, g.text.width, text.positive_number("mlp_ratio", 4.0));
  g.text.activation = activation;
  g.text.layer_norm_eps = eps;
  check_heads(text, "heads", g.text);

  check_caps(path, g);
  OpenClipConfig result{g, std::nullopt};
  if (hub_layout && top.has("preprocess_cfg")) {
    const ConfigObject pre = top.child("preprocess_cfg");
    pre.require_default("interpolation", "bicubic");
    pre.require_default("resize_mode", "shortest");
    ImageNormalization n;
    n.mean = pre.triple("mean", n.mean);
    n.std = pre.triple("std", n.std);
    result.normalization = n;
  }
  return result;
}

}  // namespace fmloc
