#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <mutex>

#include "clip/clip_model_access.hpp"
#include "clip/clip_weights.hpp"
#include "clip/linear.hpp"
#include "clip/model_config.hpp"
#include "clip/model_files.hpp"
#include "clip/transformer.hpp"
#include "fmloc/clip.hpp"
#include "image/image_input.hpp"
#include "image/preprocess.hpp"
#include "io/parallel.hpp"

namespace fmloc {

namespace fs = std::filesystem;

struct ClipModel::Impl {
  ClipModelInfo info;
  ClipOptions options;
  ClipGeometry geometry;
  ImageNormalization normalization;
  ClipWeights weights;
  Tokenizer tokenizer;

  std::mutex mutex;  // guards the workspace: one forward pass at a time
  TransformerWorkspace workspace;

  void encode_text_batch(const std::vector<std::vector<std::int32_t>>& ids, int first, int count, TextEncoding& out);
  void encode_image_batch(const float* pixels, int count, float* pooled, float* embeds);
};

std::string precision_unsupported_reason(Precision precision) {
  return precision == Precision::Bf16 ? bf16_unsupported_reason(kernel_isa()) : "";
}

ClipModel ClipModel::load(const fs::path& dir, const ClipOptions& options) {
  if (const std::string why = precision_unsupported_reason(options.precision); !why.empty())
    throw Error("ClipOptions::precision: " + why);
  return ClipModelAccess::load(dir, options,
                               options.precision == Precision::Bf16 ? KernelPrecision::Bf16 : KernelPrecision::Fp32);
}

ClipModel ClipModelAccess::load(const fs::path& dir, const ClipOptions& options, KernelPrecision precision) {
  using Impl = ClipModel::Impl;
  if (options.batch_size < 1 || options.batch_size > kMaxClipBatch)
    throw Error("ClipOptions::batch_size must be 1 to " + std::to_string(kMaxClipBatch) + ", not " +
                std::to_string(options.batch_size));
  if (options.threads < 0) throw Error("ClipOptions::threads must be 0 (all cores) or more");
  ClipModelInfo info = locate_model_files(dir, options.layout);
  const bool hf = info.layout == WeightLayout::HuggingFace;
  ClipGeometry geometry;
  std::optional<ImageNormalization> open_clip_normalization;
  if (hf) {
    geometry = read_hf_config(info.config_file);
  } else {
    OpenClipConfig config = read_open_clip_config(info.config_file);
    geometry = config.geometry;
    open_clip_normalization = config.normalization;
  }
  // Normalisation: preprocessor_config.json, else OpenCLIP's preprocess_cfg, else CLIP's constants.
  ImageNormalization normalization;
  if (fs::exists(dir / "preprocessor_config.json"))
    normalization = read_hf_preprocessor_config(dir / "preprocessor_config.json", geometry.image_size);
  else if (open_clip_normalization)
    normalization = *open_clip_normalization;

  std::string tokenizer_source;
  Tokenizer tokenizer = load_model_tokenizer(dir, tokenizer_source);
  info.tokenizer_source = tokenizer_source;
  if (tokenizer.vocab_size() != static_cast<std::size_t>(geometry.vocab_size))
    throw Error(info.config_file.string() + ": vocab_size " + std::to_string(geometry.vocab_size) +
                " disagrees with the tokenizer (" + std::to_string(tokenizer.vocab_size()) + " tokens from " +
                tokenizer_source + ")");

  ClipWeights weights =
      load_clip_weights(info.weights_file, hf ? WeightNames::HuggingFace : WeightNames::OpenClip, geometry, precision);
  auto impl = std::unique_ptr<Impl>(new Impl{std::move(info), options, geometry, normalization, std::move(weights),
                                             std::move(tokenizer), {}, {}});
  return ClipModel(std::move(impl));
}

ClipModel::ClipModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ClipModel::~ClipModel() = default;
ClipModel::ClipModel(ClipModel&&) noexcept = default;
ClipModel& ClipModel::operator=(ClipModel&&) noexcept = default;

const ClipGeometry& ClipModel::geometry() const { return impl_->geometry; }
const ImageNormalization& ClipModel::normalization() const { return impl_->normalization; }
const ClipModelInfo& ClipModel::info() const { return impl_->info; }
void ClipModel::set_threads(int threads) {
  std::lock_guard lock(impl_->mutex);
  impl_->options.threads = threads;
}
void ClipModel::set_profile(ClipProfile* profile) {
  std::lock_guard lock(impl_->mutex);
  impl_->workspace.profile.profile = profile;
}
float ClipModel::logit_scale() const { return impl_->weights.logit_scale; }
float ClipModel::logit_scale_exp() const { return std::exp(impl_->weights.logit_scale); }

std::vector<std::int32_t> ClipModel::tokenize(std::string_view text) const { return impl_->tokenizer.encode(text); }

std::vector<std::int32_t> ClipModel::input_ids(std::string_view text) const {
  const int context = impl_->geometry.context_length;
  return fit_to_context(impl_->tokenizer.encode(text, context), context, impl_->tokenizer.eot_id());
}

TextEncoding ClipModel::encode_texts(std::span<const std::string> texts) {
  std::vector<std::vector<std::int32_t>> ids;
  ids.reserve(texts.size());
  for (const auto& t : texts) ids.push_back(input_ids(t));
  return encode_input_ids(std::move(ids));
}

TextEncoding ClipModel::encode_input_ids(std::vector<std::vector<std::int32_t>> ids) {
  const ClipGeometry& g = impl_->geometry;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i].empty() || ids[i].size() > static_cast<std::size_t>(g.context_length))
      throw Error("text " + std::to_string(i) + ": " + std::to_string(ids[i].size()) +
                  " token ids, expected 1 to " + std::to_string(g.context_length));
    for (auto id : ids[i])
      if (id < 0 || id >= g.vocab_size)
        throw Error("text " + std::to_string(i) + ": token id " + std::to_string(id) + " outside the vocabulary");
  }
  const int n = static_cast<int>(ids.size());
  TextEncoding out{std::move(ids), Matrix(n, g.text.width), Matrix(n, g.embed_dim)};
  std::lock_guard lock(impl_->mutex);
  set_compute_threads(impl_->options.threads);
  constexpr int kTextsPerPass = 256;  // bounds the activations; a pass packs only the tokens up to each end token
  for (int first = 0; first < n; first += kTextsPerPass)
    impl_->encode_text_batch(out.input_ids, first, std::min(kTextsPerPass, n - first), out);
  return out;
}

void ClipModel::Impl::encode_text_batch(const std::vector<std::vector<std::int32_t>>& ids, int first, int count,
                                        TextEncoding& out) {
  const int w = geometry.text.width;
  // The causal mask keeps every position after the pooled one out of the pooled output, so only
  // positions 0..argmax(ids) are computed, and the sequences are packed row after row.
  std::vector<Segment> segments(count);
  int rows = 0;
  for (int i = 0; i < count; ++i) {
    const auto& row = ids[first + i];
    const int pooled_at = static_cast<int>(std::max_element(row.begin(), row.end()) - row.begin());
    segments[i] = {rows, pooled_at + 1};
    rows += pooled_at + 1;
  }
  float* x = workspace.activations(static_cast<std::size_t>(rows) * w);
  workspace.profile.tower = "text";
  const ProfileSink& sink = workspace.profile;
  timed(sink, "token + position embedding", 0, 12.0 * rows * w, [&] {
#pragma omp parallel for
    for (int i = 0; i < count; ++i) {
      for (int p = 0; p < segments[i].length; ++p) {
        float* xr = x + static_cast<std::size_t>(segments[i].offset + p) * w;
        weights.token_embedding_row(ids[first + i][p], xr);
        const float* pos = weights.text.positional_embedding.data() + static_cast<std::size_t>(p) * w;
        for (int c = 0; c < w; ++c) xr[c] += pos[c];
      }
    }
  });
  run_transformer(weights.text.blocks, geometry.text, x, segments, /*causal=*/true, workspace);
  float* last = workspace.pooled(static_cast<std::size_t>(count) * w);
  timed(sink, "pooling + final layer norm", 0, 16.0 * count * w, [&] {
    for (int i = 0; i < count; ++i)
      std::copy_n(x + static_cast<std::size_t>(segments[i].offset + segments[i].length - 1) * w, w,
                  last + static_cast<std::size_t>(i) * w);
    layer_norm(last, count, w, weights.text.ln_final, geometry.text.layer_norm_eps, out.pooled.row(first));
  });
  const Linear& projection = weights.text.projection;
  timed(sink, gemm_stage("projection", count, projection.out, projection.in), 2.0 * count * projection.out * projection.in, 0,
        [&] { projection.forward(out.pooled.row(first), count, out.embeds.row(first)); });
}

void ClipModel::preprocess(const ImageInput& image, float* chw) const {
  const Image decoded = decode_input(image, impl_->options.max_image_pixels);
  const PreprocessSpec spec{impl_->geometry.image_size, impl_->normalization};
  fmloc::preprocess_image(decoded, spec, chw);
}

ImageEncoding ClipModel::encode_images(std::span<const ImageInput> images) {
  const int s = impl_->geometry.image_size;
  Matrix pixels(static_cast<int>(images.size()), 3 * s * s);
  parallel_for(pixels.rows, [&](int i) { preprocess(images[i], pixels.row(i)); });
  return encode_pixels(std::move(pixels));
}

ImageEncoding ClipModel::encode_images(std::span<const fs::path> images) {
  const std::vector<ImageInput> inputs(images.begin(), images.end());
  return encode_images(inputs);
}

struct ClipTokenizer::Impl {
  Tokenizer tokenizer;
  std::string source;
};

ClipTokenizer ClipTokenizer::load(const fs::path& directory) {
  if (!fs::is_directory(directory)) throw Error(directory.string() + ": not a model directory");
  std::string source;
  Tokenizer tokenizer = load_model_tokenizer(directory, source);
  return ClipTokenizer(std::unique_ptr<Impl>(new Impl{std::move(tokenizer), std::move(source)}));
}

ClipTokenizer::ClipTokenizer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ClipTokenizer::~ClipTokenizer() = default;
ClipTokenizer::ClipTokenizer(ClipTokenizer&&) noexcept = default;
ClipTokenizer& ClipTokenizer::operator=(ClipTokenizer&&) noexcept = default;

std::vector<std::int32_t> ClipTokenizer::tokenize(std::string_view text) const { return impl_->tokenizer.encode(text); }
const std::string& ClipTokenizer::source() const { return impl_->source; }

ImageEncoding ClipModel::encode_pixels(Matrix pixels) {
  const ClipGeometry& g = impl_->geometry;
  if (pixels.cols != 3 * g.image_size * g.image_size)
    throw Error("pixel values have " + std::to_string(pixels.cols) + " values per image, the model needs 3x" +
                std::to_string(g.image_size) + "x" + std::to_string(g.image_size));
  const int n = pixels.rows;
  ImageEncoding out{std::move(pixels), Matrix(n, g.vision.width), Matrix(n, g.embed_dim)};
  std::lock_guard lock(impl_->mutex);
  set_compute_threads(impl_->options.threads);
  const int batch = std::max(1, impl_->options.batch_size);
  for (int first = 0; first < n; first += batch)
    impl_->encode_image_batch(out.pixel_values.row(first), std::min(batch, n - first), out.pooled.row(first),
                              out.embeds.row(first));
  return out;
}

void ClipModel::Impl::encode_image_batch(const float* pixels, int count, float* pooled, float* embeds) {
  const int s = geometry.image_size, p = geometry.patch_size, grid = geometry.grid(), w = geometry.vision.width;
  // Sizes in size_t: the caps of model_config.hpp keep each below 2^31, not their products.
  const int tokens = geometry.image_tokens(), patch_len = 3 * p * p;
  const std::int64_t n_patches = static_cast<std::int64_t>(count) * grid * grid;
  workspace.profile.tower = "vision";
  const ProfileSink& sink = workspace.profile;
  // im2col: one row per patch, ordered (channel, y, x) like the rows of conv1's weight.
  float* cols = workspace.patches(static_cast<std::size_t>(n_patches) * patch_len);
  timed(sink, "patch im2col", 0, 8.0 * n_patches * patch_len, [&] {
#pragma omp parallel for
    for (std::int64_t q = 0; q < n_patches; ++q) {
      const int image = static_cast<int>(q / (grid * grid)), py = static_cast<int>((q / grid) % grid),
                px = static_cast<int>(q % grid);
      float* dst = cols + static_cast<std::size_t>(q) * patch_len;
      for (int c = 0; c < 3; ++c)
        for (int y = 0; y < p; ++y) {
          const float* src = pixels + ((static_cast<std::size_t>(image) * 3 + c) * s + py * p + y) * s + px * p;
          std::copy_n(src, p, dst + (c * p + y) * p);
        }
    }
  });
  float* embedded = workspace.normed(static_cast<std::size_t>(n_patches) * w);  // free until the blocks run
  const Linear& patch_embed = weights.vision.patch_embed;
  timed(sink, gemm_stage("patch embedding", static_cast<int>(n_patches), w, patch_len), 2.0 * n_patches * w * patch_len, 0,
        [&] { patch_embed.forward(cols, static_cast<int>(n_patches), embedded); });

  // Class token first, then the patches, each plus its positional embedding.
  float* x = workspace.activations(static_cast<std::size_t>(count) * tokens * w);
  const float* pos = weights.vision.positional_embedding.data();
  const float* cls = weights.vision.class_embedding.data();
  const double token_bytes = 4.0 * count * tokens * w;
  timed(sink, "class + position embedding", 0, 3 * token_bytes, [&] {
#pragma omp parallel for
    for (std::int64_t r = 0; r < static_cast<std::int64_t>(count) * tokens; ++r) {
      const int t = static_cast<int>(r % tokens);
      const float* src = t == 0 ? cls : embedded + (static_cast<std::size_t>(r / tokens) * grid * grid + t - 1) * w;
      float* dst = x + static_cast<std::size_t>(r) * w;
      for (int c = 0; c < w; ++c) dst[c] = src[c] + pos[static_cast<std::size_t>(t) * w + c];
    }
  });
  timed(sink, "layer norm", 0, 2 * token_bytes,
        [&] { layer_norm(x, count * tokens, w, weights.vision.ln_pre, geometry.vision.layer_norm_eps, x); });
  std::vector<Segment> segments(count);
  for (int i = 0; i < count; ++i) segments[i] = {i * tokens, tokens};
  run_transformer(weights.vision.blocks, geometry.vision, x, segments, /*causal=*/false, workspace);
  float* cls_out = workspace.pooled(static_cast<std::size_t>(count) * w);
  timed(sink, "pooling + final layer norm", 0, 16.0 * count * w, [&] {
    for (int i = 0; i < count; ++i)
      std::copy_n(x + static_cast<std::size_t>(i) * tokens * w, w, cls_out + static_cast<std::size_t>(i) * w);
    layer_norm(cls_out, count, w, weights.vision.ln_post, geometry.vision.layer_norm_eps, pooled);
  });
  const Linear& projection = weights.vision.projection;
  timed(sink, gemm_stage("projection", count, projection.out, projection.in), 2.0 * count * projection.out * projection.in, 0,
        [&] { projection.forward(pooled, count, embeds); });
}

Matrix normalize_rows(const Matrix& m) {
  Matrix out = m;
  for (int r = 0; r < m.rows; ++r) {
    double sum = 0;
    for (int c = 0; c < m.cols; ++c) sum += static_cast<double>(m.row(r)[c]) * m.row(r)[c];
    const float inv = sum > 0 ? static_cast<float>(1.0 / std::sqrt(sum)) : 0.0f;
    for (int c = 0; c < m.cols; ++c) out.row(r)[c] *= inv;
  }
  return out;
}

Matrix clip_logits(const Matrix& image_embeds, const Matrix& text_embeds, float scale) {
  if (image_embeds.cols != text_embeds.cols)
    throw Error("image embeddings have " + std::to_string(image_embeds.cols) + " values, text embeddings " +
                std::to_string(text_embeds.cols));
  const Matrix a = normalize_rows(image_embeds), b = normalize_rows(text_embeds);
  Matrix logits(a.rows, b.rows);
  for (int i = 0; i < a.rows; ++i)
    for (int j = 0; j < b.rows; ++j) {
      float dot = 0;
      for (int c = 0; c < a.cols; ++c) dot += a.row(i)[c] * b.row(j)[c];
      logits.row(i)[j] = scale * dot;
    }
  return logits;
}

}  // namespace fmloc
