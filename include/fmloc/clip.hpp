#pragma once
// fmloc's CLIP engine: loads a CLIP checkpoint folder as users download it (Hugging Face layout or
// openai/OpenCLIP tensor names), tokenizes and preprocesses exactly as openai's reference code, and
// encodes images and texts on the CPU.
//
//   fmloc::ClipModel model = fmloc::ClipModel::load("clip-vit-base-patch32");
//   fmloc::Matrix text = model.encode_texts({"a photo of a chair"}).embeds;
//   fmloc::Matrix image = model.encode_images({{"office.jpg"}}).embeds;
//   fmloc::Matrix logits = fmloc::clip_logits(image, text, model.logit_scale_exp());
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/core.hpp"
#include "fmloc/export.hpp"
#include "fmloc/image.hpp"

namespace fmloc {

// The shape of a CLIP model, as read from its config files. Nothing here is a constant of one
// checkpoint: every size comes from config.json or open_clip_config.json.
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

// A row-major float32 matrix.
struct FMLOC_API Matrix {
  int rows = 0, cols = 0;
  std::vector<float> data;

  Matrix() = default;
  Matrix(int rows, int cols) : rows(rows), cols(cols), data(static_cast<std::size_t>(rows) * cols) {}
  float* row(int r) { return data.data() + static_cast<std::size_t>(r) * cols; }
  const float* row(int r) const { return data.data() + static_cast<std::size_t>(r) * cols; }
};

enum class WeightLayout {
  Auto,         // Hugging Face when config.json and model.safetensors exist, else OpenCLIP
  HuggingFace,  // config.json + model.safetensors (+ preprocessor_config.json, vocab.json, merges.txt)
  OpenClip,     // open_clip_config.json + open_clip_model.safetensors
};
// "auto", "hf", "open_clip"; parse_weight_layout throws fmloc::Error for any other name.
FMLOC_API std::string_view weight_layout_name(WeightLayout layout);
FMLOC_API WeightLayout parse_weight_layout(std::string_view name);

inline constexpr int kMaxClipBatch = 4096;

// The number format of the dense layers (every linear layer: QKV, projections, MLP, patch embedding).
enum class Precision {
  Fp32,  // float32 throughout: the default, what the reference tests check
  // Weights stored in bfloat16 and the dense layers' products in bf16 with float32 accumulation
  // (activations rounded to bf16 at their input); attention, layer norms and the rest stay float32.
  // Needs a CPU with avx512_bf16 or AMX; ClipModel::load refuses it elsewhere.
  Bf16,
};
// "fp32" or "bf16"; precision_from_name reads them back (std::nullopt for any other name).
FMLOC_API std::string_view precision_name(Precision precision);
FMLOC_API std::optional<Precision> precision_from_name(std::string_view name);
// As precision_from_name, but throws fmloc::Error for any other name, as every enum's parse does.
FMLOC_API Precision parse_precision(std::string_view name);
// Why this CPU cannot run `precision` ("bf16 needs a CPU with avx512_bf16 or AMX; ..."), "" when it can.
FMLOC_API std::string precision_unsupported_reason(Precision precision);

struct FMLOC_API ClipOptions {
  WeightLayout layout = WeightLayout::Auto;
  int threads = 0;                            // 0: all cores (or OMP_NUM_THREADS when set)
  std::uint64_t max_image_pixels = 89478485;  // larger images are refused (decompression bombs)
  int batch_size = 16;                        // images encoded per forward pass, at most kMaxClipBatch
  Precision precision = Precision::Fp32;      // of the dense layers; Bf16 needs avx512_bf16 or AMX
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

// What was loaded, for logs and for recording a model's identity.
struct FMLOC_API ClipModelInfo {
  std::filesystem::path directory;
  WeightLayout layout;                  // HuggingFace or OpenClip, never Auto
  std::filesystem::path weights_file;
  std::filesystem::path config_file;
  std::string tokenizer_source;         // "vocab.json + merges.txt" or the BPE file's path
};

struct FMLOC_API TextEncoding {
  std::vector<std::vector<std::int32_t>> input_ids;  // [T][context_length]: padded with 0, truncated keeping the end token
  Matrix pooled;  // [T, text width]: ln_final at the end token
  Matrix embeds;  // [T, embed_dim]: projected, not normalised
};

struct FMLOC_API ImageEncoding {
  Matrix pixel_values;  // [N, 3 * S * S]: the preprocessed model input, CHW per image
  Matrix pooled;        // [N, vision width]: ln_post of the class token
  Matrix embeds;        // [N, embed_dim]: projected, not normalised
};

// Where forward passes spend their time, stage by stage (fmloc bench clip --profile). Each stage
// sums its wall time, calls and work over every pass while the profile is attached.
struct FMLOC_API ClipStage {
  std::string name;    // "<tower> <stage>", GEMMs with their shape M x N x K
  long calls = 0;
  double seconds = 0;
  double flops = 0;    // floating-point operations done (0 for memory-bound stages)
  double bytes = 0;    // bytes read and written (memory-bound stages)
};
struct FMLOC_API ClipProfile {
  std::vector<ClipStage> stages;  // in order of first appearance
  void add(std::string_view name, double seconds, double flops, double bytes);
};

class FMLOC_API ClipModel {
 public:
  // Loads and validates the model folder; throws fmloc::Error naming the file and the problem.
  static ClipModel load(const std::filesystem::path& directory, const ClipOptions& options = {});
  ~ClipModel();
  ClipModel(ClipModel&&) noexcept;
  ClipModel& operator=(ClipModel&&) noexcept;

  const ClipGeometry& geometry() const;
  const ImageNormalization& normalization() const;
  const ClipModelInfo& info() const;
  void set_threads(int threads);  // 0: all cores
  // Times every stage of later forward passes into profile (not owned; nullptr stops). Costs a
  // clock read per stage, so leave it off outside measurements.
  void set_profile(ClipProfile* profile);
  float logit_scale() const;      // as stored
  float logit_scale_exp() const;  // exp(logit_scale), the factor of the logits

  // [sot] + BPE ids + [eot], no padding, no truncation.
  std::vector<std::int32_t> tokenize(std::string_view text) const;
  // The model input for one text: context_length ids, padded with 0, truncated keeping eot last.
  std::vector<std::int32_t> input_ids(std::string_view text) const;

  // Encoding is serialised per model (each call uses all threads); calls from several threads are safe.
  TextEncoding encode_texts(std::span<const std::string> texts);
  // Encodes input id rows as input_ids() returns them (pooled at the first occurrence of the largest id).
  TextEncoding encode_input_ids(std::vector<std::vector<std::int32_t>> input_ids);
  // Files, encoded bytes or pixels in memory (fmloc/image.hpp), in batches of ClipOptions::batch_size.
  ImageEncoding encode_images(std::span<const ImageInput> images);
  ImageEncoding encode_images(std::span<const std::filesystem::path> images);
  // Decodes and preprocesses one image into 3 * S * S floats (CHW), as encode_images does.
  void preprocess(const ImageInput& image, float* chw) const;
  void preprocess_image(const std::filesystem::path& image, float* chw) const { preprocess(ImageInput(image), chw); }
  // Encodes already preprocessed images: pixel_values has N rows of 3 * S * S.
  ImageEncoding encode_pixels(Matrix pixel_values);

 private:
  struct Impl;
  explicit ClipModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  friend struct ClipModelAccess;  // loading with emulated bf16 kernels, for the accuracy test
};

// CLIP's tokenizer of a model folder alone, without its weights: the folder's vocab.json +
// merges.txt, else CLIP's BPE vocabulary that fmloc ships (as ClipModel::load chooses).
class FMLOC_API ClipTokenizer {
 public:
  static ClipTokenizer load(const std::filesystem::path& directory);
  ~ClipTokenizer();
  ClipTokenizer(ClipTokenizer&&) noexcept;
  ClipTokenizer& operator=(ClipTokenizer&&) noexcept;

  // [sot] + BPE ids + [eot], no padding, no truncation.
  std::vector<std::int32_t> tokenize(std::string_view text) const;
  const std::string& source() const;  // "vocab.json + merges.txt" or the BPE file's path

 private:
  struct Impl;
  explicit ClipTokenizer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// What `fmloc embed` writes: the texts and images encoded, in the order given, as float32 tensors
// of a .safetensors file (written atomically):
//   text.input_ids [T, context] (I32), text.pooled, text.embeds, text.embeds_norm,
//   image.pixel_values [N, 3, S, S], image.pooled, image.embeds, image.embeds_norm,
//   logits_per_image [N, T] and logits_per_text [T, N] (when both are given), logit_scale, logit_scale_exp.
FMLOC_API void write_embeddings(ClipModel& model, std::span<const ImageInput> images, std::span<const std::string> texts,
                      const std::filesystem::path& file);

// Rows divided by their L2 norm.
FMLOC_API Matrix normalize_rows(const Matrix& m);
// logits_per_image [N, T] = scale · normalize(image) · normalize(text)ᵀ
FMLOC_API Matrix clip_logits(const Matrix& image_embeds, const Matrix& text_embeds, float scale);

}  // namespace fmloc
