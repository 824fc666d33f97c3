#include "clip/attention_kernel.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

#include "clip/vector_math.hpp"
#include "io/cpu_features.hpp"

namespace fmloc {
namespace {

#if defined(__GNUC__)  // and clang
#pragma GCC diagnostic ignored "-Wpsabi"  // the wide vectors only live inside the target functions below
#endif

using vmath::Floats16;
using vmath::Floats8;

// The kernel is written once over a vector type V of N floats and always inlined into one function
// per instruction set, so that each copy is compiled for it.
template <typename V>
constexpr int kLanes = sizeof(V) / sizeof(float);

template <typename V>
[[gnu::always_inline]] inline V load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename V>
[[gnu::always_inline]] inline void store(float* p, V v) {
  std::memcpy(p, &v, sizeof v);
}
template <typename V>
[[gnu::always_inline]] inline float lane_max(V v) {
  float m = v[0];
  for (int i = 1; i < kLanes<V>; ++i) m = std::max(m, v[i]);
  return m;
}
template <typename V>
[[gnu::always_inline]] inline float lane_sum(V v) {
  float s = 0;
  for (int i = 0; i < kLanes<V>; ++i) s += v[i];
  return s;
}

constexpr int kTileRows = 6;

// c[r][k·N..] = scale · Σ_j a[r][j] b[j][k·N..] over j < depth, for R rows of a and C vectors of
// columns of b: the scores q kᵀ (b is k transposed) and the output p v (scale 1, which is exact).
template <typename V, int R, int C>
[[gnu::always_inline]] inline void product_tile(const float* a, int lda, const float* b, int ldb, int depth, float scale,
                                                float* c, int ldc) {
  constexpr int N = kLanes<V>;
  V acc[R][C] = {};
  for (int j = 0; j < depth; ++j) {
    V bj[C];
    for (int k = 0; k < C; ++k) bj[k] = load<V>(b + static_cast<std::size_t>(j) * ldb + k * N);
    for (int r = 0; r < R; ++r) {
      const float x = a[static_cast<std::size_t>(r) * lda + j];
      for (int k = 0; k < C; ++k) acc[r][k] += x * bj[k];
    }
  }
  for (int r = 0; r < R; ++r)
    for (int k = 0; k < C; ++k) store<V>(c + static_cast<std::size_t>(r) * ldc + k * N, acc[r][k] * scale);
}

// Softmax of row[0, valid) in place over whole vectors; row[valid, padded) becomes 0.
template <typename V>
[[gnu::always_inline]] inline void softmax_row(float* row, int valid, int padded) {
  constexpr int N = kLanes<V>;
  std::fill(row + valid, row + padded, -std::numeric_limits<float>::infinity());
  V m = load<V>(row);
  for (int j = N; j < padded; j += N) {
    const V x = load<V>(row + j);
    m = x > m ? x : m;
  }
  const float max = lane_max(m);
  for (int j = 0; j < padded; j += N) store<V>(row + j, vmath::exp(load<V>(row + j) - max));
  std::fill(row + valid, row + padded, 0.0f);
  V sum = {};
  for (int j = 0; j < padded; j += N) sum += load<V>(row + j);
  const float inv = 1.0f / lane_sum(sum);
  for (int j = 0; j < padded; j += N) store<V>(row + j, load<V>(row + j) * inv);
}

int padded_length(int length, int lanes) { return (length + 2 * lanes - 1) / (2 * lanes) * (2 * lanes); }

template <typename V>
[[gnu::always_inline]] inline void attend(const float* q, const float* k, const float* v, int ld, int length,
                                          int head_dim, bool causal, float scale, float* out, int ldo, float* scratch) {
  constexpr int N = kLanes<V>;
  const int padded = padded_length(length, N);
  float* kt = scratch;                                            // [head_dim][padded]
  float* scores = scratch + static_cast<std::size_t>(head_dim) * padded;  // [length][padded]
  for (int d = 0; d < head_dim; ++d) {
    float* row = kt + static_cast<std::size_t>(d) * padded;
    for (int j = 0; j < length; ++j) row[j] = k[static_cast<std::size_t>(j) * ld + d];
    std::fill(row + length, row + padded, 0.0f);
  }
  for (int j = 0; j < padded; j += 2 * N) {
    int i = 0;
    for (; i + kTileRows <= length; i += kTileRows)
      product_tile<V, kTileRows, 2>(q + static_cast<std::size_t>(i) * ld, ld, kt + j, padded, head_dim, scale,
                                  scores + static_cast<std::size_t>(i) * padded + j, padded);
    for (; i < length; ++i)
      product_tile<V, 1, 2>(q + static_cast<std::size_t>(i) * ld, ld, kt + j, padded, head_dim, scale,
                          scores + static_cast<std::size_t>(i) * padded + j, padded);
  }
  for (int i = 0; i < length; ++i) softmax_row<V>(scores + static_cast<std::size_t>(i) * padded, causal ? i + 1 : length, padded);
  // Four vectors of columns at a time with AVX-512's 32 registers, two with AVX2's 16.
  constexpr int kMaxColumns = N == 16 ? 4 : 2;
  for (int c = 0; c < head_dim;) {
    const int columns = std::min(kMaxColumns, (head_dim - c) / N);
    auto rows = [&]<int C>() {
      int i = 0;
      for (; i + kTileRows <= length; i += kTileRows)
        product_tile<V, kTileRows, C>(scores + static_cast<std::size_t>(i) * padded, padded, v + c, ld, length, 1.0f,
                                      out + static_cast<std::size_t>(i) * ldo + c, ldo);
      for (; i < length; ++i)
        product_tile<V, 1, C>(scores + static_cast<std::size_t>(i) * padded, padded, v + c, ld, length, 1.0f,
                              out + static_cast<std::size_t>(i) * ldo + c, ldo);
    };
    if (columns >= 4) {
      if constexpr (kMaxColumns >= 4) rows.template operator()<4>();
    } else if (columns >= 2) {
      rows.template operator()<2>();
    } else {
      rows.template operator()<1>();
    }
    c += columns * N;
  }
}

#if defined(__x86_64__)
__attribute__((target("avx512f"))) void attend_avx512(const float* q, const float* k, const float* v, int ld,
                                                      int length, int head_dim, bool causal, float scale, float* out,
                                                      int ldo, float* scratch) {
  attend<Floats16>(q, k, v, ld, length, head_dim, causal, scale, out, ldo, scratch);
}

__attribute__((target("avx2,fma"))) void attend_avx2(const float* q, const float* k, const float* v, int ld, int length,
                                                    int head_dim, bool causal, float scale, float* out, int ldo,
                                                    float* scratch) {
  attend<Floats8>(q, k, v, ld, length, head_dim, causal, scale, out, ldo, scratch);
}

#endif

int lanes_for(int head_dim) {
  if (vector_isa() == VectorIsa::Avx512 && head_dim % 16 == 0) return 16;
  if (vector_isa() != VectorIsa::Baseline && head_dim % 8 == 0) return 8;
  return 0;
}

}  // namespace

bool attention_kernel_fits(int head_dim) { return lanes_for(head_dim) > 0; }

std::size_t attention_scratch_floats(int length, int head_dim) {
  const std::size_t padded = static_cast<std::size_t>(padded_length(length, 16));
  return (static_cast<std::size_t>(head_dim) + static_cast<std::size_t>(length)) * padded;
}

void attend_head(const float* q, const float* k, const float* v, int ld, int length, int head_dim, bool causal,
                 float scale, float* out, int ldo, float* scratch) {
#if defined(__x86_64__)
  if (lanes_for(head_dim) == 16) return attend_avx512(q, k, v, ld, length, head_dim, causal, scale, out, ldo, scratch);
  if (lanes_for(head_dim) == 8) return attend_avx2(q, k, v, ld, length, head_dim, causal, scale, out, ldo, scratch);
#endif
}

}  // namespace fmloc
