#include "clip/attention_kernel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace fmloc {
namespace {

// softmax(scale · q kᵀ, masked when causal) v in double precision, for one head of a packed qkv.
std::vector<double> reference(const std::vector<float>& qkv, int ld, int width, int length, int head_dim, bool causal,
                              float scale) {
  std::vector<double> out(static_cast<std::size_t>(length) * head_dim);
  for (int i = 0; i < length; ++i) {
    const int valid = causal ? i + 1 : length;
    std::vector<double> p(valid);
    double max = -1e300, sum = 0;
    for (int j = 0; j < valid; ++j) {
      double dot = 0;
      for (int d = 0; d < head_dim; ++d) dot += double(qkv[i * ld + d]) * qkv[j * ld + width + d];
      p[j] = dot * scale;
      max = std::max(max, p[j]);
    }
    for (double& x : p) sum += x = std::exp(x - max);
    for (int d = 0; d < head_dim; ++d) {
      double acc = 0;
      for (int j = 0; j < valid; ++j) acc += p[j] / sum * qkv[j * ld + 2 * width + d];
      out[static_cast<std::size_t>(i) * head_dim + d] = acc;
    }
  }
  return out;
}

// Every row-tile remainder (lengths around multiples of 6 and of the padded columns), the head
// widths of CLIP's towers and of the small test models (8 and 24 take the AVX2 path on an AVX-512
// CPU), causal or not; the output lands in its columns of a wider row and nowhere else.
TEST(AttentionKernel, MatchesSoftmaxAttentionInDoublePrecision) {
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(0.0f, 1.5f);
  int checked = 0;
  for (int head_dim : {8, 16, 24, 64, 80}) {
    if (!attention_kernel_fits(head_dim)) continue;
    for (int length : {1, 2, 5, 6, 7, 13, 32, 33, 50, 77, 197}) {
      for (bool causal : {false, true}) {
        const int width = 2 * head_dim, ld = 3 * width + 5, ldo = width + 3;
        std::vector<float> qkv(static_cast<std::size_t>(length) * ld);
        for (float& x : qkv) x = normal(rng);
        std::vector<float> out(static_cast<std::size_t>(length) * ldo, 7.0f);
        std::vector<float> scratch(attention_scratch_floats(length, head_dim), -1.0f);
        const float scale = 1.0f / std::sqrt(float(head_dim));
        // The second head: q, k and v start head_dim columns in, and so does its output.
        const float* q = qkv.data() + head_dim;
        attend_head(q, q + width, q + 2 * width, ld, length, head_dim, causal, scale, out.data() + head_dim, ldo,
                    scratch.data());
        std::vector<float> shifted(qkv.begin() + head_dim, qkv.end());
        shifted.resize(qkv.size());
        const std::vector<double> want = reference(shifted, ld, width, length, head_dim, causal, scale);
        for (int i = 0; i < length; ++i)
          for (int c = 0; c < ldo; ++c) {
            const float got = out[static_cast<std::size_t>(i) * ldo + c];
            if (c < head_dim || c >= 2 * head_dim) {
              ASSERT_EQ(got, 7.0f) << "wrote outside its columns: row " << i << " column " << c;
            } else {
              ASSERT_NEAR(got, want[static_cast<std::size_t>(i) * head_dim + c - head_dim], 2e-5)
                  << "head_dim " << head_dim << " length " << length << " causal " << causal << " row " << i;
            }
          }
        ++checked;
      }
    }
  }
  if (checked == 0) GTEST_SKIP() << "this CPU has neither AVX2 with FMA nor AVX-512F";
}

}  // namespace
}  // namespace fmloc
