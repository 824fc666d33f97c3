#pragma once
// Dense layers on oneDNN's matmul. Measured on these shapes (2 cores, AVX-512) it is 1.5x faster
// than OpenBLAS sgemm at the 50 rows of one ViT-B/32 image and 1.1x at batch 8, so every weight
// matrix is packed once at load into the layout oneDNN's kernel wants, with the bias and what
// follows the product (activation, residual sum) fused into the same kernel. Each row count gets
// its own primitive (see linear.cpp): with AVX-512 that selects the brgemm kernels.
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "fmloc/clip.hpp"

namespace fmloc {

struct Linear;
class HugePageArena;

// What happens to x · Wᵀ + b before it is stored in y.
enum class Epilogue {
  Store,       // y = x · Wᵀ + b
  Accumulate,  // y += x · Wᵀ + b (residual connections)
  Activate,    // y = act(x · Wᵀ + b) (the first MLP layer)
};

// How a kernel multiplies (ClipOptions::precision, plus the emulation the accuracy test runs).
enum class KernelPrecision {
  Fp32,
  // Weights packed in bf16 and x rounded to bf16 per call, oneDNN's bf16 matmul with float32
  // accumulation and output (avx512_core_bf16 or AMX).
  Bf16,
  // The same rounding of weights and x (to nearest even), then a float32 product: the bf16 path's
  // numbers, within accumulation order, on any CPU.
  Bf16Emulated,
};

// A matmul kernel for one layer. Its packed weights live in packed_weights, an arena the kernels of
// one model share (and keep alive). Rows (the batch) are given per call.
class LinearKernel {
 public:
  LinearKernel(const Linear& layer, std::shared_ptr<HugePageArena> packed_weights, Epilogue epilogue,
               Activation activation = Activation::QuickGelu, KernelPrecision precision = KernelPrecision::Fp32);
  ~LinearKernel();
  void run(const float* x, int rows, float* y) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// c[m, n] = alpha · a[m, k] · b[n, k]ᵀ and c[m, n] = a[m, k] · b[k, n] (row-major, with leading
// dimensions), by oneDNN's sgemm: the small per-head products of attention, called inside the
// OpenMP loop over heads, where oneDNN runs them single-threaded.
void gemm_nt(int m, int n, int k, float alpha, const float* a, int lda, const float* b, int ldb, float* c, int ldc);
void gemm_nn(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc);

// The instruction set oneDNN's kernels use on this CPU ("avx512_core", "avx2", ...).
std::string kernel_isa();
// Why oneDNN cannot run bf16 kernels with instruction set `isa` (a kernel_isa() name), "" when it can.
std::string bf16_unsupported_reason(const std::string& isa);

// x rounded to the nearest bfloat16 (ties to even), as its upper 16 bits; NaN stays NaN.
inline std::uint16_t to_bf16(float x) {
  std::uint32_t bits;
  std::memcpy(&bits, &x, 4);
  const bool nan = (bits & 0x7fffffffu) > 0x7f800000u;
  return static_cast<std::uint16_t>(nan ? (bits >> 16) | 0x40u : (bits + 0x7fffu + ((bits >> 16) & 1u)) >> 16);
}
inline float from_bf16(std::uint16_t h) {
  const std::uint32_t bits = static_cast<std::uint32_t>(h) << 16;
  float x;
  std::memcpy(&x, &bits, 4);
  return x;
}

}  // namespace fmloc
