#pragma once
// Dense layers on top of OpenBLAS sgemm.
#include "clip/clip_weights.hpp"

namespace fmloc {

// y[rows, out] = x[rows, in] · W^T, or y += x · W^T with accumulate. The bias is not added.
void linear_matmul(const float* x, int rows, const Linear& layer, float* y, bool accumulate = false);
// y[r, :] += bias for each of rows rows.
void add_bias(float* y, int rows, const std::vector<float>& bias);
// y[rows, out] = x[rows, in] · W^T + b
void linear_forward(const float* x, int rows, const Linear& layer, float* y);
// y[rows, out] += x[rows, in] · W^T + b: the residual connections.
void linear_accumulate(const float* x, int rows, const Linear& layer, float* y);

// c[m, n] = alpha · a[m, k] · b[n, k]^T, with leading dimensions; the small per-head products of
// attention, called from inside the OpenMP loop over heads (OpenBLAS then stays single-threaded).
void gemm_nt(int m, int n, int k, float alpha, const float* a, int lda, const float* b, int ldb, float* c, int ldc);
// c[m, n] = a[m, k] · b[k, n]
void gemm_nn(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc);

// The thread count OpenBLAS and our OpenMP loops use; 0 means all cores.
void set_compute_threads(int threads);
int compute_threads();
// Which kernel OpenBLAS picked for this CPU ("SkylakeX", "Haswell", ...).
const char* blas_core_name();

}  // namespace fmloc
