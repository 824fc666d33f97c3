// Model configs (clip/model_config.hpp): the input as config.json, open_clip_config.json and
// preprocessor_config.json. A geometry that is accepted must keep inside fmloc's caps, and every
// size fmloc computes from it must fit: in int where the code computes it in int, and in size_t
// (with room for the largest batch) where it computes buffer sizes.
#include <climits>
#include <cstdint>
#include <initializer_list>

#include "clip/model_config.hpp"
#include "fmloc/clip.hpp"
#include "fuzz_support.hpp"

namespace {

using fmloc::ClipGeometry;
using fmloc::TowerGeometry;

// a * b * ..., or 0 when it would overflow `limit`.
std::uint64_t product(std::initializer_list<std::uint64_t> factors, std::uint64_t limit) {
  std::uint64_t p = 1;
  for (const std::uint64_t f : factors)
    if (__builtin_mul_overflow(p, f, &p) || p > limit) return 0;
  return p;
}

void check_tower(const TowerGeometry& t, int tokens) {
  FUZZ_CHECK(t.width >= 1 && t.width <= fmloc::kMaxClipWidth);
  FUZZ_CHECK(t.heads >= 1 && t.width % t.heads == 0 && t.head_dim() >= 1);
  FUZZ_CHECK(t.layers >= 1 && t.layers <= fmloc::kMaxClipLayers);
  FUZZ_CHECK(t.mlp_hidden >= 1 && t.mlp_hidden <= fmloc::kMaxClipMlpWidth);
  FUZZ_CHECK(t.layer_norm_eps > 0);
  const std::uint64_t batch = fmloc::kMaxClipBatch;
  // Computed in int: a batch's rows, the fused QKV width, attention tasks.
  FUZZ_CHECK(product({batch, std::uint64_t(tokens)}, INT_MAX) != 0);
  FUZZ_CHECK(product({3, std::uint64_t(t.width)}, INT_MAX) != 0);
  FUZZ_CHECK(product({batch, std::uint64_t(t.heads)}, INT_MAX) != 0);
  // Buffer sizes in size_t (floats): activations, MLP, attention scores, one layer's weights.
  FUZZ_CHECK(product({batch, std::uint64_t(tokens), std::uint64_t(t.mlp_hidden)}, SIZE_MAX / 4) != 0);
  FUZZ_CHECK(product({batch, std::uint64_t(t.heads), std::uint64_t(tokens), std::uint64_t(tokens)}, SIZE_MAX / 4) != 0);
  FUZZ_CHECK(product({std::uint64_t(t.layers), std::uint64_t(t.width), std::uint64_t(t.mlp_hidden), 2}, SIZE_MAX / 4) != 0);
}

void check_geometry(const ClipGeometry& g) {
  FUZZ_CHECK(g.image_size >= 1 && g.image_size <= fmloc::kMaxClipImageSize);
  FUZZ_CHECK(g.patch_size >= 1 && g.image_size % g.patch_size == 0);
  FUZZ_CHECK(g.grid() * g.grid() <= fmloc::kMaxClipPatches);
  FUZZ_CHECK(g.context_length >= 1 && g.context_length <= fmloc::kMaxClipContext);
  FUZZ_CHECK(g.vocab_size >= 1 && g.vocab_size <= fmloc::kMaxClipVocabulary);
  FUZZ_CHECK(g.embed_dim >= 1 && g.embed_dim <= fmloc::kMaxClipWidth);
  check_tower(g.vision, g.image_tokens());
  check_tower(g.text, g.context_length);
  const std::uint64_t s = g.image_size, p = g.patch_size, batch = fmloc::kMaxClipBatch;
  // In int: one image's pixel values, one patch's values.
  FUZZ_CHECK(product({3, s, s}, INT_MAX) != 0);
  FUZZ_CHECK(product({3, p, p}, INT_MAX) != 0);
  // In size_t: a batch's pixels and patch columns, the token embedding table.
  FUZZ_CHECK(product({batch, 3, s, s}, SIZE_MAX / 4) != 0);
  FUZZ_CHECK(product({std::uint64_t(g.vocab_size), std::uint64_t(g.text.width)}, SIZE_MAX / 4) != 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  const auto path = fuzz::scratch_file("config.json", fuzz::as_text(data, size));
  int image_size = 224;
  fuzz::run([&] {
    const ClipGeometry g = read_hf_config(path);
    check_geometry(g);
    image_size = g.image_size;
  });
  fuzz::run([&] {
    const OpenClipConfig config = read_open_clip_config(path);
    check_geometry(config.geometry);
  });
  return fuzz::run([&] {
    const ImageNormalization n = read_hf_preprocessor_config(path, image_size);
    for (const float s : n.std) FUZZ_CHECK(s > 0);
  });
}
