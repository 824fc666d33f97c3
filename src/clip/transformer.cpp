#include "clip/transformer.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "clip/attention_kernel.hpp"
#include "clip/linear.hpp"
#include "clip/vector_math.hpp"

namespace fmloc {
namespace {

// Softmax of the first `valid` entries of a row in place; entries past it (masked) become 0.
void softmax_row(float* row, int valid, int length) {
  float max = row[0];
  for (int j = 1; j < valid; ++j) max = std::max(max, row[j]);
  float sum = 0;
#pragma omp simd reduction(+ : sum)
  for (int j = 0; j < valid; ++j) {
    row[j] = vmath::exp(row[j] - max);
    sum += row[j];
  }
  const float inv = 1.0f / sum;
#pragma omp simd
  for (int j = 0; j < valid; ++j) row[j] *= inv;
  std::fill(row + valid, row + length, 0.0f);
}

// attention[rows, W] = concat over heads of softmax(q kᵀ / sqrt(hd) + mask) v, per segment. OpenMP
// splits the (segment, head) pairs across threads; each runs its head single-threaded, with the
// register-blocked kernel where it fits the CPU and head width, else with two oneDNN products.
void attention(const float* qkv, std::span<const Segment> segments, int width, int heads, bool causal,
               float* out, TransformerWorkspace& workspace) {
  const int hd = width / heads, ld = 3 * width;
  int max_len = 0;
  for (const auto& s : segments) max_len = std::max(max_len, s.length);
  const bool kernel = attention_kernel_fits(hd);
  const std::size_t scratch_size =
      kernel ? attention_scratch_floats(max_len, hd) : static_cast<std::size_t>(max_len) * max_len;
  float* scratch = workspace.scores(scratch_size * omp_get_max_threads());
  const int tasks = static_cast<int>(segments.size()) * heads;
  const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
#pragma omp parallel for schedule(dynamic)
  for (int task = 0; task < tasks; ++task) {
    const Segment& s = segments[task / heads];
    const int h = task % heads, len = s.length;
    const float* q = qkv + static_cast<std::size_t>(s.offset) * ld + h * hd;
    float* o = out + static_cast<std::size_t>(s.offset) * width + h * hd;
    float* p = scratch + scratch_size * omp_get_thread_num();
    if (kernel) {
      attend_head(q, q + width, q + 2 * width, ld, len, hd, causal, scale, o, width, p);
      continue;
    }
    gemm_nt(len, len, hd, scale, q, ld, q + width, ld, p, len);
    for (int i = 0; i < len; ++i) softmax_row(p + static_cast<std::size_t>(i) * len, causal ? i + 1 : len, len);
    gemm_nn(len, hd, len, p, len, q + 2 * width, ld, o, width);
  }
}

}  // namespace

void layer_norm(const float* x, int rows, int w, const LayerNormWeights& ln, float eps, float* y) {
  const float* gamma = ln.weight.data();
  const float* beta = ln.bias.data();
#pragma omp parallel for if (rows >= 16)
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + static_cast<std::size_t>(r) * w;
    float* yr = y + static_cast<std::size_t>(r) * w;
    float sum = 0;
#pragma omp simd reduction(+ : sum)
    for (int c = 0; c < w; ++c) sum += xr[c];
    const float mean = sum / w;
    float squares = 0;
#pragma omp simd reduction(+ : squares)
    for (int c = 0; c < w; ++c) squares += (xr[c] - mean) * (xr[c] - mean);
    const float inv_std = 1.0f / std::sqrt(squares / w + eps);
#pragma omp simd
    for (int c = 0; c < w; ++c) yr[c] = (xr[c] - mean) * inv_std * gamma[c] + beta[c];
  }
}

void run_transformer(std::span<const BlockWeights> blocks, const TowerGeometry& g, float* x,
                     std::span<const Segment> segments, bool causal, TransformerWorkspace& workspace) {
  int rows = 0;
  double attention_flops = 0;
  for (const auto& s : segments) {
    rows = std::max(rows, s.offset + s.length);
    attention_flops += 4.0 * s.length * s.length * g.width;  // q kᵀ and p v
  }
  const std::size_t r = static_cast<std::size_t>(rows);
  float* normed = workspace.normed(r * g.width);
  float* qkv = workspace.qkv(r * 3 * g.width);
  float* attended = workspace.attention(r * g.width);
  float* hidden = workspace.hidden(r * g.mlp_hidden);
  const ProfileSink& sink = workspace.profile;
  const double norm_bytes = 8.0 * r * g.width;
  auto dense = [&](const char* name, const Linear& layer, const float* in, float* out) {
    timed(sink, gemm_stage(name, rows, layer.out, layer.in), 2.0 * rows * layer.out * layer.in, 0,
          [&] { layer.forward(in, rows, out); });
  };
  for (const BlockWeights& b : blocks) {
    timed(sink, "layer norm", 0, norm_bytes, [&] { layer_norm(x, rows, g.width, b.ln_1, g.layer_norm_eps, normed); });
    dense("qkv", b.qkv, normed, qkv);
    timed(sink, "attention", attention_flops, 0,
          [&] { attention(qkv, segments, g.width, g.heads, causal, attended, workspace); });
    dense("out_proj + residual", b.out_proj, attended, x);
    timed(sink, "layer norm", 0, norm_bytes, [&] { layer_norm(x, rows, g.width, b.ln_2, g.layer_norm_eps, normed); });
    dense("fc1 + activation", b.fc1, normed, hidden);
    dense("fc2 + residual", b.fc2, hidden, x);
  }
}

}  // namespace fmloc
