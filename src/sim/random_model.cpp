#include "sim/random_model.hpp"

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "clip/clip_weights.hpp"
#include "fmloc/core.hpp"
#include "io/safetensors.hpp"

namespace fmloc {
namespace {

std::uint16_t f32_to_f16(float f) {
  // Round to nearest even; the values written here are small and normal, so no special cases.
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  const std::uint32_t sign = (bits >> 16) & 0x8000u;
  const int exp = static_cast<int>((bits >> 23) & 0xff) - 127 + 15;
  if (exp <= 0) return static_cast<std::uint16_t>(sign);
  std::uint32_t mant = bits & 0x7fffffu;
  std::uint32_t half = sign | (static_cast<std::uint32_t>(exp) << 10) | (mant >> 13);
  const std::uint32_t rest = mant & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (half & 1u))) ++half;
  return static_cast<std::uint16_t>(half);
}

nlohmann::json tower_config(const TowerGeometry& t, int embed_dim) {
  return {{"hidden_size", t.width},
          {"intermediate_size", t.mlp_hidden},
          {"num_hidden_layers", t.layers},
          {"num_attention_heads", t.heads},
          {"hidden_act", activation_name(t.activation)},
          {"layer_norm_eps", t.layer_norm_eps},
          {"projection_dim", embed_dim}};
}

}  // namespace

ClipGeometry vit_b32_geometry() {
  ClipGeometry g;
  g.image_size = 224;
  g.patch_size = 32;
  g.vision = {768, 12, 12, 3072, Activation::QuickGelu, 1e-5f};
  g.context_length = 77;
  g.vocab_size = 49408;
  g.text = {512, 12, 8, 2048, Activation::QuickGelu, 1e-5f};
  g.embed_dim = 512;
  return g;
}

void write_random_clip_model(const std::filesystem::path& dir, const ClipGeometry& g, std::uint64_t seed) {
  std::filesystem::create_directories(dir);
  nlohmann::json config = {{"model_type", "clip"}, {"projection_dim", g.embed_dim}};
  config["text_config"] = tower_config(g.text, g.embed_dim);
  config["text_config"]["max_position_embeddings"] = g.context_length;
  config["text_config"]["vocab_size"] = g.vocab_size;
  config["vision_config"] = tower_config(g.vision, g.embed_dim);
  config["vision_config"]["image_size"] = g.image_size;
  config["vision_config"]["patch_size"] = g.patch_size;
  write_file_atomic(dir / "config.json", config.dump(2));
  write_file_atomic(dir / "preprocessor_config.json",
                    nlohmann::json{{"crop_size", {{"height", g.image_size}, {"width", g.image_size}}},
                                   {"size", {{"shortest_edge", g.image_size}}}}
                        .dump(2));

  SafetensorsWriter writer;
  std::uint64_t state = seed * 6364136223846793005ull + 1442695040888963407ull;
  std::vector<std::uint16_t> values;
  for (const TensorSpec& spec : clip_tensor_specs(WeightNames::HuggingFace, g)) {
    std::size_t n = 1;
    for (auto d : spec.shape) n *= static_cast<std::size_t>(d);
    const bool is_norm = spec.name.find("norm") != std::string::npos;  // also HF's "pre_layrnorm"
    const bool is_norm_weight = is_norm && spec.name.ends_with(".weight");
    values.resize(n);
    for (auto& v : values) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const float uniform = static_cast<float>(state >> 40) / static_cast<float>(1u << 24) - 0.5f;  // [-0.5, 0.5)
      float x = 0.04f * uniform;
      if (is_norm) x = (is_norm_weight ? 1.0f : 0.0f) + 0.2f * uniform;
      if (spec.name == "logit_scale") x = std::log(100.0f);
      v = f32_to_f16(x);
    }
    writer.add(spec.name, DType::F16, spec.shape,
               {reinterpret_cast<const std::uint8_t*>(values.data()), values.size() * sizeof(std::uint16_t)});
  }
  writer.write(dir / "model.safetensors");
}

}  // namespace fmloc
