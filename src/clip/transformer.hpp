#pragma once
// The pre-LayerNorm transformer both CLIP towers share, run over a batch of sequences packed row
// after row: x = x + attn(ln_1(x)); x = x + fc2(act(fc1(ln_2(x)))).
#include <span>
#include <vector>

#include "clip/clip_weights.hpp"
#include "clip/profile.hpp"

namespace fmloc {

// One sequence of a packed batch: rows [offset, offset + length) of the activations.
struct Segment {
  int offset = 0;
  int length = 0;
};

// Scratch buffers of a forward pass, one per role. They only grow, so that repeated calls allocate
// (and touch fresh pages) only when a batch is larger than any before.
class TransformerWorkspace {
 public:
  // The transformer's own buffers.
  float* normed(std::size_t n) { return grow(normed_, n); }
  float* qkv(std::size_t n) { return grow(qkv_, n); }
  float* attention(std::size_t n) { return grow(attention_, n); }
  float* hidden(std::size_t n) { return grow(hidden_, n); }
  float* scores(std::size_t n) { return grow(scores_, n); }
  // The towers' buffers around it: the residual stream, patches, pooled rows.
  float* activations(std::size_t n) { return grow(activations_, n); }
  float* patches(std::size_t n) { return grow(patches_, n); }
  float* pooled(std::size_t n) { return grow(pooled_, n); }

  ProfileSink profile;  // where stages are timed, when a profile is attached

 private:
  static float* grow(std::vector<float>& buffer, std::size_t n) {
    if (buffer.size() < n) buffer.resize(n);
    return buffer.data();
  }
  std::vector<float> normed_, qkv_, attention_, hidden_, scores_, activations_, patches_, pooled_;
};

// LayerNorm of rows rows of width w, biased variance (PyTorch's), in float32.
void layer_norm(const float* x, int rows, int w, const LayerNormWeights& ln, float eps, float* y);

// Runs every block on x [rows, width] in place. With causal, position i attends to positions <= i
// of its own segment only (the text tower); otherwise to the whole segment (the vision tower).
void run_transformer(std::span<const BlockWeights> blocks, const TowerGeometry& geometry, float* x,
                     std::span<const Segment> segments, bool causal, TransformerWorkspace& workspace);

}  // namespace fmloc
