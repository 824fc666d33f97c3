#include "clip/linear.hpp"

#include <omp.h>

#include <oneapi/dnnl/dnnl.hpp>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "clip/clip_weights.hpp"
#include "fmloc/core.hpp"
#include "io/huge_page_arena.hpp"

namespace fmloc {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

// The row count the weights are packed for (one ViT image's tokens, about); the layout oneDNN
// chooses depends on the columns only, and every row count runs on it.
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

// A primitive made for the exact row count runs oneDNN's brgemm kernels, 1.2-2x faster on these
// shapes than one runtime-sized primitive (its plain sgemm, which for bf16 even repacks the
// weights on every call). The packed layout does not depend on the rows, so one packed copy serves
// every row count; primitives are made on first use of a row count and kept (a few hundred
// microseconds each, shared through oneDNN's own cache).
struct LinearKernel::Impl {
  memory::dim in, out;
  KernelPrecision precision;
  dnnl::primitive_attr attr;
  std::shared_ptr<HugePageArena> packed_weights;  // holds weights' buffer, so it goes before weights
  memory weights, bias;
  bool has_bias;
  mutable std::mutex mutex;
  mutable std::unordered_map<int, dnnl::matmul> by_rows;

  dt math() const { return precision == KernelPrecision::Bf16 ? dt::bf16 : dt::f32; }

  dnnl::matmul::primitive_desc describe(memory::dim rows, const memory::desc& weights_md) const {
    const memory::desc src({rows, in}, math(), tag::ab), dst({rows, out}, dt::f32, tag::ab);
    const memory::desc bias_md({1, out}, dt::f32, tag::ab);
    const auto desc = has_bias ? dnnl::matmul::desc(src, weights_md, bias_md, dst) : dnnl::matmul::desc(src, weights_md, dst);
    return dnnl::matmul::primitive_desc(desc, attr, cpu_engine());
  }

  const dnnl::matmul& kernel_for(int rows) const {
    constexpr std::size_t kMaxKept = 256;  // row counts seen; text batches vary, so bound the set
    std::lock_guard lock(mutex);
    auto it = by_rows.find(rows);
    if (it != by_rows.end()) return it->second;
    if (by_rows.size() >= kMaxKept) by_rows.clear();
    return by_rows.emplace(rows, dnnl::matmul(describe(rows, weights.get_desc()))).first->second;
  }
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

LinearKernel::LinearKernel(const Linear& layer, std::shared_ptr<HugePageArena> packed_weights, Epilogue epilogue,
                           Activation activation, KernelPrecision precision)
    : impl_(std::make_unique<Impl>()) {
  Impl& k = *impl_;
  k.in = layer.in;
  k.out = layer.out;
  k.precision = precision;
  k.has_bias = !layer.bias.empty();
  dnnl::post_ops post;
  if (epilogue == Epilogue::Accumulate) post.append_sum(1.0f);
  if (epilogue == Epilogue::Activate) post.append_eltwise(1.0f, eltwise_of(activation), activation == Activation::QuickGelu ? 1.702f : 0.0f, 0.0f);
  k.attr.set_post_ops(post);
  memory::desc packed_md = k.describe(kPackingRows, memory::desc({k.in, k.out}, k.math(), tag::any)).weights_desc();
  // Without brgemm (AVX2 CPUs) oneDNN's gemm keeps the weights plain, [in, out] row-major. Rows of
  // a multiple of 4 KiB make its loads alias in the cache (fc1 of ViT-B/16, 768x3072, ran at 55 %
  // of the other shapes' speed with ONEDNN_MAX_CPU_ISA=avx2), and the transposed layout does not.
  const memory::desc plain_md({k.in, k.out}, k.math(), tag::ab);
  if (packed_md == plain_md && k.out * memory::data_type_size(k.math()) % 4096 == 0)
    packed_md = memory::desc({k.in, k.out}, k.math(), tag::ba);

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
  memory plain({{k.in, k.out}, dt::f32, tag::ba}, cpu_engine(), const_cast<float*>(weight));
  k.packed_weights = std::move(packed_weights);
  k.weights = memory(packed_md, cpu_engine(), k.packed_weights->allocate(packed_md.get_size()));
  dnnl::reorder(plain, k.weights).execute(stream, plain, k.weights);
  if (k.has_bias) {
    k.bias = memory({{1, k.out}, dt::f32, tag::ab}, cpu_engine());
    std::copy(layer.bias.begin(), layer.bias.end(), static_cast<float*>(k.bias.get_data_handle()));
  }
  stream.wait();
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
