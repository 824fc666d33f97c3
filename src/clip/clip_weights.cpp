#include "clip/clip_weights.hpp"

#include <algorithm>
#include <cstring>
#include <set>
#include <string>
#include <utility>

#include "fmloc/core.hpp"
#include "io/huge_page_arena.hpp"

namespace fmloc {
namespace {

using Shape = std::vector<std::int64_t>;

bool is_known_buffer(const std::string& name) {
  return name.ends_with("position_ids") || name == "attn_mask" || name.ends_with(".attn_mask");
}

// Where build_weights gets its tensors: the checked file, or a recorder that lists what it asks for.
class TensorSource {
 public:
  virtual ~TensorSource() = default;
  virtual std::vector<float> take(const std::string& name, const Shape& shape) = 0;
  // A tensor left in the mapped file (the large token embedding); nullptr from the recorder.
  virtual const TensorInfo* take_mapped(const std::string& name, const Shape& shape) = 0;
  // Packs a layer into its kernel as soon as it is loaded and takes back its float32 weights, so
  // that only one layer's converted copy exists next to the packed ones; the recorder packs nothing.
  virtual void pack(Linear& layer, Epilogue epilogue, Activation activation) = 0;
  // n floats for weights on their way to packing, in memory a packed layer gave back when one fits.
  virtual std::vector<float> buffer(std::size_t n) = 0;
  // Takes back a buffer that take() or buffer() returned, for a later one to reuse.
  virtual void recycle(std::vector<float> buffer) = 0;
};

// Float32 buffers for the weights on their way to packing. Each layer's buffer is reused for the
// next one: fresh memory costs ~10 µs per 4 KiB page on some machines, far more than converting
// into memory already touched, and a model's weights are hundreds of megabytes.
class WeightBuffers {
 public:
  // A buffer of n values, the smallest kept one that is large enough, or a new one. Tensors too
  // small to be packed (biases, norms) get their own, so that no large buffer stays with them.
  std::vector<float> get(std::size_t n) {
    auto fits = kept_.end();
    if (n >= kSmallest)
      for (auto it = kept_.begin(); it != kept_.end(); ++it)
        if (it->capacity() >= n && (fits == kept_.end() || it->capacity() < fits->capacity())) fits = it;
    if (fits == kept_.end()) return std::vector<float>(n);
    std::vector<float> buffer = std::move(*fits);
    kept_.erase(fits);
    buffer.resize(n);
    return buffer;
  }
  void put(std::vector<float> buffer) {
    if (buffer.capacity() >= kSmallest) kept_.push_back(std::move(buffer));
  }

 private:
  static constexpr std::size_t kSmallest = 1 << 16;
  std::vector<std::vector<float>> kept_;
};

// Hands out the tensors of one file by name, checking dtype and shape, and remembers which were
// used so that tensors the geometry does not explain can be reported.
class FileSource : public TensorSource {
 public:
  FileSource(const SafetensorsFile& file, std::string geometry_note, KernelPrecision precision)
      : file_(file), note_(std::move(geometry_note)), precision_(precision) {}

  const TensorInfo* take_mapped(const std::string& name, const Shape& shape) override {
    const TensorInfo* t = file_.find(name);
    if (!t) throw Error(where(name) + "is missing" + note_);
    if (t->dtype != DType::F32 && t->dtype != DType::F16 && t->dtype != DType::BF16)
      throw Error(where(name) + "has dtype " + std::string(dtype_name(t->dtype)) + ", expected F32, F16 or BF16");
    if (t->shape != shape)
      throw Error(where(name) + "has shape " + t->shape_string() + ", expected " + shape_string(shape) + note_);
    used_.insert(name);
    return t;
  }

  std::vector<float> take(const std::string& name, const Shape& shape) override {
    const TensorInfo& tensor = *take_mapped(name, shape);
    std::vector<float> values = buffer(static_cast<std::size_t>(tensor.numel()));
    file_.to_f32(tensor, values);
    file_.release(tensor);
    return values;
  }

  void pack(Linear& layer, Epilogue epilogue, Activation activation) override {
    layer.kernel = std::make_shared<LinearKernel>(layer, packed_weights_, epilogue, activation, precision_);
    recycle(std::exchange(layer.weight, {}));
  }

  std::vector<float> buffer(std::size_t n) override { return buffers_.get(n); }
  void recycle(std::vector<float> buffer) override { buffers_.put(std::move(buffer)); }

  void check_nothing_left() const {
    std::string unknown;
    int count = 0;
    for (const auto& t : file_.tensors()) {
      if (used_.count(t.name) || is_known_buffer(t.name)) continue;
      if (count++ < 3) unknown += (unknown.empty() ? "'" : ", '") + t.name + "'";
    }
    if (count > 0)
      throw Error(file_.path().string() + ": " + std::to_string(count) + " unexpected tensor" +
                  (count > 1 ? "s " : " ") + unknown + (count > 3 ? ", ..." : "") +
                  ": the file does not match the config" + note_);
  }

 private:
  std::string where(const std::string& name) const { return file_.path().string() + ": tensor '" + name + "' "; }

  const SafetensorsFile& file_;
  std::string note_;
  std::set<std::string> used_;
  KernelPrecision precision_;
  WeightBuffers buffers_;
  std::shared_ptr<HugePageArena> packed_weights_ = std::make_shared<HugePageArena>();
};

class SpecRecorder : public TensorSource {
 public:
  std::vector<float> take(const std::string& name, const Shape& shape) override {
    specs.push_back({name, shape});
    return {};
  }
  const TensorInfo* take_mapped(const std::string& name, const Shape& shape) override {
    take(name, shape);
    return nullptr;
  }
  void pack(Linear&, Epilogue, Activation) override {}
  std::vector<float> buffer(std::size_t n) override { return std::vector<float>(n); }
  void recycle(std::vector<float>) override {}
  std::vector<TensorSpec> specs;
};

LayerNormWeights layer_norm(TensorSource& source, const std::string& prefix, int width) {
  return {source.take(prefix + ".weight", {width}), source.take(prefix + ".bias", {width})};
}

Linear linear(TensorSource& source, const std::string& prefix, int in, int out) {
  return {in, out, source.take(prefix + ".weight", {out, in}), source.take(prefix + ".bias", {out})};
}

// openai stores projections as [in, out] for x @ proj; the forward pass wants [out, in].
Linear projection_from_openai(TensorSource& source, const std::string& name, int in, int out) {
  const std::vector<float> m = source.take(name, {in, out});
  std::vector<float> t(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) t[(i % out) * in + i / out] = m[i];
  return {in, out, std::move(t), {}};
}

std::string describe(const ClipGeometry& g) {
  auto tower = [](const TowerGeometry& t) {
    return "width " + std::to_string(t.width) + ", " + std::to_string(t.layers) + " layers, mlp " +
           std::to_string(t.mlp_hidden);
  };
  return " (config: image " + std::to_string(g.image_size) + "/" + std::to_string(g.patch_size) +
         ", vision " + tower(g.vision) + "; text " + tower(g.text) + ", context " +
         std::to_string(g.context_length) + ", vocab " + std::to_string(g.vocab_size) + "; embed " +
         std::to_string(g.embed_dim) + ")";
}

Linear concat_qkv(TensorSource& source, Linear q, Linear k, Linear v) {
  Linear qkv{q.in, 3 * q.out, source.buffer(q.weight.size() + k.weight.size() + v.weight.size()), {}};
  std::ranges::copy(v.weight, std::ranges::copy(k.weight, std::ranges::copy(q.weight, qkv.weight.begin()).out).out);
  qkv.bias = std::move(q.bias);
  qkv.bias.insert(qkv.bias.end(), k.bias.begin(), k.bias.end());
  qkv.bias.insert(qkv.bias.end(), v.bias.begin(), v.bias.end());
  for (Linear* l : {&q, &k, &v}) source.recycle(std::move(l->weight));
  return qkv;
}

std::vector<BlockWeights> load_blocks(TensorSource& source, WeightNames names, const std::string& prefix,
                                      const TowerGeometry& t) {
  std::vector<BlockWeights> blocks;
  const int w = t.width, h = t.mlp_hidden;
  for (int l = 0; l < t.layers; ++l) {
    const std::string p = prefix + std::to_string(l) + ".";
    BlockWeights b;
    if (names == WeightNames::HuggingFace) {
      b.ln_1 = layer_norm(source, p + "layer_norm1", w);
      b.qkv = concat_qkv(source, linear(source, p + "self_attn.q_proj", w, w), linear(source, p + "self_attn.k_proj", w, w),
                         linear(source, p + "self_attn.v_proj", w, w));
      b.out_proj = linear(source, p + "self_attn.out_proj", w, w);
      b.ln_2 = layer_norm(source, p + "layer_norm2", w);
      b.fc1 = linear(source, p + "mlp.fc1", w, h);
      b.fc2 = linear(source, p + "mlp.fc2", h, w);
    } else {
      b.ln_1 = layer_norm(source, p + "ln_1", w);
      b.qkv = {w, 3 * w, source.take(p + "attn.in_proj_weight", {3 * w, w}), source.take(p + "attn.in_proj_bias", {3 * w})};
      b.out_proj = linear(source, p + "attn.out_proj", w, w);
      b.ln_2 = layer_norm(source, p + "ln_2", w);
      b.fc1 = linear(source, p + "mlp.c_fc", w, h);
      b.fc2 = linear(source, p + "mlp.c_proj", h, w);
    }
    source.pack(b.qkv, Epilogue::Store, t.activation);
    source.pack(b.out_proj, Epilogue::Accumulate, t.activation);
    source.pack(b.fc1, Epilogue::Activate, t.activation);
    source.pack(b.fc2, Epilogue::Accumulate, t.activation);
    blocks.push_back(std::move(b));
  }
  return blocks;
}


ClipWeights build_weights(TensorSource& source, WeightNames names, const ClipGeometry& g) {
  ClipWeights w;
  const int wv = g.vision.width, wt = g.text.width, e = g.embed_dim, p = g.patch_size;
  const bool hf = names == WeightNames::HuggingFace;
  VisionWeights& v = w.vision;
  TextWeights& t = w.text;

  v.patch_embed = {3 * p * p, wv,
                   source.take(hf ? "vision_model.embeddings.patch_embedding.weight" : "visual.conv1.weight", {wv, 3, p, p}),
                   {}};
  source.pack(v.patch_embed, Epilogue::Store, g.vision.activation);
  v.class_embedding = source.take(hf ? "vision_model.embeddings.class_embedding" : "visual.class_embedding", {wv});
  v.positional_embedding = source.take(
      hf ? "vision_model.embeddings.position_embedding.weight" : "visual.positional_embedding", {g.image_tokens(), wv});
  v.ln_pre = layer_norm(source, hf ? "vision_model.pre_layrnorm" : "visual.ln_pre", wv);
  v.blocks = load_blocks(source, names, hf ? "vision_model.encoder.layers." : "visual.transformer.resblocks.", g.vision);
  v.ln_post = layer_norm(source, hf ? "vision_model.post_layernorm" : "visual.ln_post", wv);
  v.projection = hf ? Linear{wv, e, source.take("visual_projection.weight", {e, wv}), {}}
                    : projection_from_openai(source, "visual.proj", wv, e);
  source.pack(v.projection, Epilogue::Store, g.vision.activation);

  t.token_embedding = source.take_mapped(hf ? "text_model.embeddings.token_embedding.weight" : "token_embedding.weight",
                                         {g.vocab_size, wt});
  t.positional_embedding = source.take(
      hf ? "text_model.embeddings.position_embedding.weight" : "positional_embedding", {g.context_length, wt});
  t.blocks = load_blocks(source, names, hf ? "text_model.encoder.layers." : "transformer.resblocks.", g.text);
  t.ln_final = layer_norm(source, hf ? "text_model.final_layer_norm" : "ln_final", wt);
  t.projection = hf ? Linear{wt, e, source.take("text_projection.weight", {e, wt}), {}}
                    : projection_from_openai(source, "text_projection", wt, e);
  source.pack(t.projection, Epilogue::Store, g.text.activation);
  const std::vector<float> scale = source.take("logit_scale", {});
  w.logit_scale = scale.empty() ? 0.0f : scale[0];
  return w;
}

}  // namespace

void ClipWeights::token_embedding_row(std::int32_t id, float* out) const {
  const TensorInfo& t = *text.token_embedding;
  const std::size_t width = static_cast<std::size_t>(t.shape[1]);
  const std::uint8_t* row = t.data + static_cast<std::size_t>(id) * width * dtype_size(t.dtype);
  for (std::size_t i = 0; i < width; ++i) {
    std::uint16_t half;
    switch (t.dtype) {
      case DType::F32: std::memcpy(out + i, row + 4 * i, 4); break;
      case DType::F16: std::memcpy(&half, row + 2 * i, 2); out[i] = f16_to_f32(half); break;
      default: std::memcpy(&half, row + 2 * i, 2); out[i] = bf16_to_f32(half); break;
    }
  }
}

ClipWeights load_clip_weights(const std::filesystem::path& path, WeightNames names, const ClipGeometry& g,
                              KernelPrecision precision) {
  auto file = std::make_unique<SafetensorsFile>(path);
  FileSource source(*file, describe(g), precision);
  ClipWeights w = build_weights(source, names, g);
  source.check_nothing_left();
  w.file = std::move(file);
  return w;
}

std::vector<TensorSpec> clip_tensor_specs(WeightNames names, const ClipGeometry& geometry) {
  SpecRecorder recorder;
  build_weights(recorder, names, geometry);
  return recorder.specs;
}

}  // namespace fmloc
