#include "clip/linear.hpp"

#include <omp.h>

#include <oneapi/dnnl/dnnl.hpp>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "clip/clip_weights.hpp"
#include "fmloc/error.hpp"

namespace fmloc {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

// The row count the bf16 weights are packed for; the layout oneDNN chooses depends on the
// columns, and every row count runs on it.
constexpr memory::dim kPackingRows = 64;

const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

dnnl::algorithm eltwise_of(Activation activation) {
  switch (activation) {
    case Activation::QuickGelu: return dnnl::algorithm::eltwise_swish;  // x · sigmoid(alpha x), alpha = 1.702
    case Activation::Gelu: return dnnl::algorithm::eltwise_gelu_erf;
    case Activation::GeluTanh: return dnnl::algorithm::eltwise_gelu_tanh;
  }
  return dnnl::algorithm::eltwise_gelu_erf;
}

}  // namespace

struct LinearKernel::Impl {
  memory::dim in, out;
  KernelPrecision precision;
  dnnl::matmul matmul;  // fp32: one primitive for every row count; bf16: by_rows
  memory weights, bias;
  bool has_bias;
  dnnl::primitive_attr attr;
  // oneDNN 2.6 runs bf16 with runtime rows only on its gemm kernel, which repacks the weights on
  // every call; its brgemm kernel, 2-3x faster here, needs the rows fixed: one primitive per row
  // count, all on the same packed weights.
  mutable std::mutex mutex;
  mutable std::map<int, dnnl::matmul> by_rows;

  const dnnl::matmul& kernel_for(int rows) const;
};

namespace {

// x[n] rounded to bf16 into out[n], by the threads of the forward pass when there is enough.
void round_to_bf16(const float* x, std::size_t n, std::uint16_t* out) {
  constexpr std::size_t kChunk = 16384;
  const auto chunks = static_cast<std::int64_t>((n + kChunk - 1) / kChunk);
#pragma omp parallel for if (chunks > 1)
  for (std::int64_t c = 0; c < chunks; ++c) {
    const std::size_t end = std::min(n, static_cast<std::size_t>(c + 1) * kChunk);
#pragma omp simd
    for (std::size_t i = static_cast<std::size_t>(c) * kChunk; i < end; ++i) out[i] = to_bf16(x[i]);
  }
}

void round_through_bf16(const float* x, std::size_t n, float* out) {
#pragma omp parallel for simd if (n > 16384)
  for (std::size_t i = 0; i < n; ++i) out[i] = from_bf16(to_bf16(x[i]));
}

// The activations rounded to bf16 at a kernel's input: one buffer per thread, only growing.
template <typename T>
T* input_buffer(std::size_t n) {
  thread_local std::vector<T> buffer;
  if (buffer.size() < n) buffer.resize(n);
  return buffer.data();
}

}  // namespace

LinearKernel::LinearKernel(const Linear& layer, Epilogue epilogue, Activation activation, KernelPrecision precision)
    : impl_(std::make_unique<Impl>()) {
  const memory::dim in = layer.in, out = layer.out;
  const dt math = precision == KernelPrecision::Bf16 ? dt::bf16 : dt::f32;
  // Rows are only known per call: DNNL_RUNTIME_DIM_VAL keeps one kernel for every batch size.
  const bool bf16 = precision == KernelPrecision::Bf16;
  const memory::dim rows = bf16 ? kPackingRows : DNNL_RUNTIME_DIM_VAL;
  const memory::desc src({rows, in}, math, tag::ab);
  const memory::desc dst({rows, out}, dt::f32, tag::ab);
  const memory::desc weights_any({in, out}, math, tag::any);
  const memory::desc bias_md({1, out}, dt::f32, tag::ab);
  dnnl::post_ops post;
  if (epilogue == Epilogue::Accumulate) post.append_sum(1.0f);
  if (epilogue == Epilogue::Activate) post.append_eltwise(1.0f, eltwise_of(activation), activation == Activation::QuickGelu ? 1.702f : 0.0f, 0.0f);
  dnnl::primitive_attr attr;
  attr.set_post_ops(post);
  const bool has_bias = !layer.bias.empty();
  const auto desc = has_bias ? dnnl::matmul::desc(src, weights_any, bias_md, dst) : dnnl::matmul::desc(src, weights_any, dst);
  const dnnl::matmul::primitive_desc pd(desc, attr, cpu_engine());

  // W is [out, in] row-major, i.e. the [in, out] matrix oneDNN multiplies by in layout "ba". The
  // reorder into a bf16 layout rounds to nearest even, as round_through_bf16 does for emulation.
  std::vector<float> rounded;
  const float* weight = layer.weight.data();
  if (precision == KernelPrecision::Bf16Emulated) {
    rounded.resize(layer.weight.size());
    round_through_bf16(weight, rounded.size(), rounded.data());
    weight = rounded.data();
  }
  dnnl::stream stream(cpu_engine());
  memory plain({{in, out}, dt::f32, tag::ba}, cpu_engine(), const_cast<float*>(weight));
  memory packed(pd.weights_desc(), cpu_engine());
  dnnl::reorder(plain, packed).execute(stream, plain, packed);
  memory bias;
  if (has_bias) {
    bias = memory(bias_md, cpu_engine());
    std::copy(layer.bias.begin(), layer.bias.end(), static_cast<float*>(bias.get_data_handle()));
  }
  stream.wait();
  impl_->in = in;
  impl_->out = out;
  impl_->precision = precision;
  impl_->matmul = dnnl::matmul(pd);
  impl_->weights = packed;
  impl_->bias = bias;
  impl_->has_bias = has_bias;
  impl_->attr = attr;
}

const dnnl::matmul& LinearKernel::Impl::kernel_for(int rows) const {
  if (precision != KernelPrecision::Bf16) return matmul;
  std::lock_guard lock(mutex);
  auto it = by_rows.find(rows);
  if (it == by_rows.end()) {
    const memory::desc src({rows, in}, dt::bf16, tag::ab), dst({rows, out}, dt::f32, tag::ab);
    const auto desc = has_bias ? dnnl::matmul::desc(src, weights.get_desc(), bias.get_desc(), dst)
                               : dnnl::matmul::desc(src, weights.get_desc(), dst);
    it = by_rows.emplace(rows, dnnl::matmul(dnnl::matmul::primitive_desc(desc, attr, cpu_engine()))).first;
  }
  return it->second;
}

LinearKernel::~LinearKernel() = default;

void LinearKernel::run(const float* x, int rows, float* y) const {
  if (rows == 0) return;
  const Impl& k = *impl_;
  const std::size_t n = static_cast<std::size_t>(rows) * k.in;
  memory src;
  switch (k.precision) {
    case KernelPrecision::Fp32:
      src = memory({{rows, k.in}, dt::f32, tag::ab}, cpu_engine(), const_cast<float*>(x));
      break;
    case KernelPrecision::Bf16: {
      std::uint16_t* rounded = input_buffer<std::uint16_t>(n);
      round_to_bf16(x, n, rounded);
      src = memory({{rows, k.in}, dt::bf16, tag::ab}, cpu_engine(), rounded);
      break;
    }
    case KernelPrecision::Bf16Emulated: {
      float* rounded = input_buffer<float>(n);
      round_through_bf16(x, n, rounded);
      src = memory({{rows, k.in}, dt::f32, tag::ab}, cpu_engine(), rounded);
      break;
    }
  }
  const memory dst({{rows, k.out}, dt::f32, tag::ab}, cpu_engine(), y);
  dnnl::stream stream(cpu_engine());
  std::unordered_map<int, memory> args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, k.weights}, {DNNL_ARG_DST, dst}};
  if (k.has_bias) args[DNNL_ARG_BIAS] = k.bias;
  k.kernel_for(rows).execute(stream, args);
  stream.wait();
}

void gemm_nt(int m, int n, int k, float alpha, const float* a, int lda, const float* b, int ldb, float* c, int ldc) {
  if (dnnl_sgemm('N', 'T', m, n, k, alpha, a, lda, b, ldb, 0.0f, c, ldc) != dnnl_success)
    throw Error("oneDNN sgemm failed");
}

void gemm_nn(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc) {
  if (dnnl_sgemm('N', 'N', m, n, k, 1.0f, a, lda, b, ldb, 0.0f, c, ldc) != dnnl_success)
    throw Error("oneDNN sgemm failed");
}

void set_compute_threads(int threads) {
  // OpenMP's own default, read before fmloc first changes it: every core, or OMP_NUM_THREADS.
  static const int default_threads = std::max(1, omp_get_max_threads());
  omp_set_num_threads(threads > 0 ? threads : default_threads);
}

std::string kernel_isa() {
  switch (dnnl::get_effective_cpu_isa()) {
    case dnnl::cpu_isa::avx512_core_amx: return "avx512_core_amx";
    case dnnl::cpu_isa::avx512_core_bf16: return "avx512_core_bf16";
    case dnnl::cpu_isa::avx512_core_vnni: return "avx512_core_vnni";
    case dnnl::cpu_isa::avx512_core: return "avx512_core";
    case dnnl::cpu_isa::avx2_vnni: return "avx2_vnni";
    case dnnl::cpu_isa::avx2: return "avx2";
    case dnnl::cpu_isa::avx: return "avx";
    case dnnl::cpu_isa::sse41: return "sse41";
    default: return "other";
  }
}

std::string bf16_unsupported_reason(const std::string& isa) {
  if (isa == "avx512_core_bf16" || isa == "avx512_core_amx") return "";
  return "bf16 precision needs a CPU with avx512_bf16 or AMX; oneDNN runs this one with " + isa +
         " (ONEDNN_MAX_CPU_ISA may limit it)";
}

}  // namespace fmloc
