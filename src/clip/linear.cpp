#include "clip/linear.hpp"

#include <cblas.h>
#include <omp.h>

#include <algorithm>
#include <thread>

namespace fmloc {

void linear_matmul(const float* x, int rows, const Linear& layer, float* y, bool accumulate) {
  // Each thread computes its own block of output columns with a single-threaded sgemm (OpenBLAS's
  // OpenMP build stays single-threaded inside a parallel region): every thread packs only its slice
  // of the weights, and the few rows of a small batch are not split into fragments.
  const int in = layer.in, out = layer.out;
  const float beta = accumulate ? 1.0f : 0.0f;
  const int threads = std::min(omp_get_max_threads(), std::max(1, out / 64));
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), n = omp_get_num_threads();
    const int block = (out + n - 1) / n;
    const int first = std::min(out, ((block * t) + 15) / 16 * 16);
    const int last = t == n - 1 ? out : std::min(out, ((block * (t + 1)) + 15) / 16 * 16);
    if (last > first)
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, rows, last - first, in, 1.0f, x, in,
                  layer.weight.data() + static_cast<std::size_t>(first) * in, in, beta, y + first, out);
  }
}

void add_bias(float* y, int rows, const std::vector<float>& bias) {
  if (bias.empty()) return;
  const int n = static_cast<int>(bias.size());
#pragma omp parallel for if (rows >= 64)
  for (int r = 0; r < rows; ++r) {
    float* yr = y + static_cast<std::size_t>(r) * n;
#pragma omp simd
    for (int c = 0; c < n; ++c) yr[c] += bias[c];
  }
}

void linear_forward(const float* x, int rows, const Linear& layer, float* y) {
  linear_matmul(x, rows, layer, y);
  add_bias(y, rows, layer.bias);
}

void linear_accumulate(const float* x, int rows, const Linear& layer, float* y) {
  add_bias(y, rows, layer.bias);
  linear_matmul(x, rows, layer, y, /*accumulate=*/true);
}

void gemm_nt(int m, int n, int k, float alpha, const float* a, int lda, const float* b, int ldb, float* c, int ldc) {
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, m, n, k, alpha, a, lda, b, ldb, 0.0f, c, ldc);
}

void gemm_nn(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc) {
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, m, n, k, 1.0f, a, lda, b, ldb, 0.0f, c, ldc);
}

void set_compute_threads(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::thread::hardware_concurrency());
  if (threads <= 0) threads = 1;
  openblas_set_num_threads(threads);
  omp_set_num_threads(threads);
}

int compute_threads() { return omp_get_max_threads(); }

const char* blas_core_name() { return openblas_get_corename(); }

}  // namespace fmloc
