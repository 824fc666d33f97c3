#pragma once
// CLIP's weights in the form the forward pass wants (float32, linear layers as [out, in] with q, k
// and v packed into one matrix), loaded from either tensor naming: Hugging Face's model.safetensors
// or openai/OpenCLIP's state dict. Every tensor is checked against the geometry on load.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fmloc/clip.hpp"
#include "clip/linear.hpp"
#include "io/safetensors.hpp"

namespace fmloc {

enum class WeightNames { HuggingFace, OpenClip };

struct Linear {
  int in = 0, out = 0;
  std::vector<float> weight;  // [out, in], row-major; released once packed into the kernel
  std::vector<float> bias;    // [out], empty when the layer has none
  std::shared_ptr<const LinearKernel> kernel = nullptr;

  // y = x · Wᵀ + b, followed by the layer's epilogue (see LinearKernel).
  void forward(const float* x, int rows, float* y) const { kernel->run(x, rows, y); }
};

struct LayerNormWeights {
  std::vector<float> weight, bias;
};

struct BlockWeights {
  LayerNormWeights ln_1, ln_2;
  Linear qkv;       // [3W, W]: rows q, then k, then v
  Linear out_proj;  // [W, W]
  Linear fc1;       // [H, W]
  Linear fc2;       // [W, H]
};

struct VisionWeights {
  Linear patch_embed;  // conv1 as a matrix [W, 3*P*P] over (channel, y, x) patch vectors, no bias
  std::vector<float> class_embedding;      // [W]
  std::vector<float> positional_embedding; // [grid²+1, W]
  LayerNormWeights ln_pre, ln_post;
  std::vector<BlockWeights> blocks;
  Linear projection;  // [E, W], no bias
};

struct TextWeights {
  // Token embeddings stay in the mapped file (49408 rows, converted row by row when looked up).
  const TensorInfo* token_embedding = nullptr;  // [vocab, W]
  std::vector<float> positional_embedding;      // [context, W]
  std::vector<BlockWeights> blocks;
  LayerNormWeights ln_final;
  Linear projection;  // [E, W], no bias
};

struct ClipWeights {
  std::unique_ptr<SafetensorsFile> file;  // kept open for the token embedding rows
  VisionWeights vision;
  TextWeights text;
  float logit_scale = 0;  // as stored; logits use exp(logit_scale)

  // Writes token_embedding[id] as float32 into out (width floats).
  void token_embedding_row(std::int32_t id, float* out) const;
};

struct TensorSpec {
  std::string name;
  std::vector<std::int64_t> shape;
};
// Every tensor a model of this geometry has under these names, in load order.
std::vector<TensorSpec> clip_tensor_specs(WeightNames names, const ClipGeometry& geometry);

// Opens the safetensors file and loads it for the geometry, checking that every expected tensor is
// present with a floating-point dtype and the expected shape, and that no unknown tensor is left.
// Each layer is packed into its matmul kernel at `precision` as it is read, and the file's pages
// are dropped from resident memory once converted.
ClipWeights load_clip_weights(const std::filesystem::path& file, WeightNames names, const ClipGeometry& geometry,
                              KernelPrecision precision = KernelPrecision::Fp32);

}  // namespace fmloc
