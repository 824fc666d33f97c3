#include "clip/linear.hpp"

#include <omp.h>

#include <oneapi/dnnl/dnnl.hpp>
#include <thread>

#include "clip/clip_weights.hpp"
#include "fmloc/error.hpp"
#include "io/huge_page_arena.hpp"

namespace fmloc {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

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
  std::shared_ptr<HugePageArena> packed_weights;  // holds weights' buffer, so it goes after weights
  dnnl::matmul matmul;
  memory weights, bias;
  bool has_bias;
};

LinearKernel::LinearKernel(const Linear& layer, std::shared_ptr<HugePageArena> packed_weights, Epilogue epilogue,
                           Activation activation)
    : impl_(std::make_unique<Impl>()) {
  const memory::dim in = layer.in, out = layer.out;
  // Rows are only known per call: DNNL_RUNTIME_DIM_VAL keeps one kernel for every batch size.
  const memory::desc src({DNNL_RUNTIME_DIM_VAL, in}, dt::f32, tag::ab);
  const memory::desc dst({DNNL_RUNTIME_DIM_VAL, out}, dt::f32, tag::ab);
  const memory::desc weights_any({in, out}, dt::f32, tag::any);
  const memory::desc bias_md({1, out}, dt::f32, tag::ab);
  dnnl::post_ops post;
  if (epilogue == Epilogue::Accumulate) post.append_sum(1.0f);
  if (epilogue == Epilogue::Activate) post.append_eltwise(1.0f, eltwise_of(activation), activation == Activation::QuickGelu ? 1.702f : 0.0f, 0.0f);
  dnnl::primitive_attr attr;
  attr.set_post_ops(post);
  const bool has_bias = !layer.bias.empty();
  const auto desc = has_bias ? dnnl::matmul::desc(src, weights_any, bias_md, dst) : dnnl::matmul::desc(src, weights_any, dst);
  const dnnl::matmul::primitive_desc pd(desc, attr, cpu_engine());

  // W is [out, in] row-major, i.e. the [in, out] matrix oneDNN multiplies by in layout "ba".
  dnnl::stream stream(cpu_engine());
  memory plain({{in, out}, dt::f32, tag::ba}, cpu_engine(), const_cast<float*>(layer.weight.data()));
  memory packed(pd.weights_desc(), cpu_engine(), packed_weights->allocate(pd.weights_desc().get_size()));
  dnnl::reorder(plain, packed).execute(stream, plain, packed);
  memory bias;
  if (has_bias) {
    bias = memory(bias_md, cpu_engine());
    std::copy(layer.bias.begin(), layer.bias.end(), static_cast<float*>(bias.get_data_handle()));
  }
  stream.wait();
  *impl_ = {in, out, std::move(packed_weights), dnnl::matmul(pd), packed, bias, has_bias};
}

LinearKernel::~LinearKernel() = default;

void LinearKernel::run(const float* x, int rows, float* y) const {
  if (rows == 0) return;
  const Impl& k = *impl_;
  const memory src({{rows, k.in}, dt::f32, tag::ab}, cpu_engine(), const_cast<float*>(x));
  const memory dst({{rows, k.out}, dt::f32, tag::ab}, cpu_engine(), y);
  dnnl::stream stream(cpu_engine());
  std::unordered_map<int, memory> args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, k.weights}, {DNNL_ARG_DST, dst}};
  if (k.has_bias) args[DNNL_ARG_BIAS] = k.bias;
  k.matmul.execute(stream, args);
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

}  // namespace fmloc
