#include "patchnetvlad/network.hpp"

#include <fmt/format.h>

#include <oneapi/dnnl/dnnl.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

// The state_dict indices of VGG16's 13 convolutions in features[:-2], and the max pools after
// conv1_2, conv2_2, conv3_3 and conv4_3 (layers 1, 3, 6, 9 counting from 0).
constexpr int kConvIndices[] = {0, 2, 5, 7, 10, 12, 14, 17, 19, 21, 24, 26, 28};
constexpr int kConvChannels[] = {64, 64, 128, 128, 256, 256, 256, 512, 512, 512, 512, 512, 512};
bool pool_after(int layer) { return layer == 1 || layer == 3 || layer == 6 || layer == 9; }

const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

void gemm_nn(int m, int n, int k, const float* a, const float* b, float* c) {
  if (dnnl_sgemm('N', 'N', m, n, k, 1.0f, a, k, b, n, 0.0f, c, n) != dnnl_success) throw Error("oneDNN sgemm failed");
}

// F.normalize of each column of a rows x cols row-major matrix: v / max(||v||, 1e-12), the norms
// summed in double. Row by row, so that the columns of long matrices stream through the cache.
void normalize_columns(float* m, std::size_t rows, std::size_t cols) {
  std::vector<double> sums(cols, 0.0);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) sums[c] += double(m[r * cols + c]) * m[r * cols + c];
  std::vector<float> norms(cols);
  for (std::size_t c = 0; c < cols; ++c) norms[c] = std::max(static_cast<float>(std::sqrt(sums[c])), 1e-12f);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) m[r * cols + c] /= norms[c];
}

// NetVLAD's two normalisations of [clusters * dim, cols] VLAD columns: within each cluster's dim
// rows (intra-normalisation), then over all.
void normalize_vlad(float* v, int clusters, int dim, std::size_t cols) {
  for (int k = 0; k < clusters; ++k) normalize_columns(v + std::size_t(k) * dim * cols, dim, cols);
  normalize_columns(v, std::size_t(clusters) * dim, cols);
}

class ShapeCheck {
 public:
  ShapeCheck(const TorchCheckpoint& checkpoint, const std::string& name) : checkpoint_(checkpoint), name_(name) {}
  // The tensor's values after checking its shape (-1: any extent, returned through `extents`).
  std::vector<float> get(const std::string& key, std::vector<std::int64_t> shape) const {
    const CheckpointTensor& t = checkpoint_.tensor(key);
    bool fits = t.shape.size() == shape.size();
    for (std::size_t i = 0; fits && i < shape.size(); ++i) fits = shape[i] < 0 || shape[i] == t.shape[i];
    if (!fits)
      throw Error(fmt::format("{}: {} has shape [{}], not the [{}] of a VGG16 Patch-NetVLAD model with WPCA", printable(name_),
                              key, fmt::join(t.shape, ", "), fmt::join(shape, ", ")));
    return t.values;
  }
  std::int64_t extent(const std::string& key, std::size_t axis) const {
    const CheckpointTensor& t = checkpoint_.tensor(key);
    if (t.shape.size() <= axis || t.shape[axis] < 1 || t.shape[axis] > (1 << 20))
      throw Error(fmt::format("{}: {} has shape [{}]", printable(name_), key, fmt::join(t.shape, ", ")));
    return t.shape[axis];
  }

 private:
  const TorchCheckpoint& checkpoint_;
  const std::string& name_;
};

}  // namespace

PatchNetVladWeights patchnetvlad_weights(const TorchCheckpoint& checkpoint, const std::string& name) {
  const ShapeCheck check(checkpoint, name);
  PatchNetVladWeights w;
  int in = 3;
  for (int i = 0; i < 13; ++i) {
    const std::string key = fmt::format("encoder.{}.", kConvIndices[i]);
    const int out = kConvChannels[i];
    w.encoder.push_back({out, in, check.get(key + "weight", {out, in, 3, 3}), check.get(key + "bias", {out})});
    in = out;
  }
  w.clusters = static_cast<int>(check.extent("pool.centroids", 0));
  w.dim = in;
  w.centroids = check.get("pool.centroids", {w.clusters, w.dim});
  w.assign = check.get("pool.conv.weight", {w.clusters, w.dim, 1, 1});
  if (checkpoint.find("pool.conv.bias")) w.assign_bias = check.get("pool.conv.bias", {w.clusters});
  w.num_pcs = static_cast<int>(check.extent("WPCA.0.weight", 0));
  w.wpca_weight = check.get("WPCA.0.weight", {w.num_pcs, std::int64_t(w.clusters) * w.dim, 1, 1});
  w.wpca_bias = check.get("WPCA.0.bias", {w.num_pcs});
  return w;
}

// The primitives of one input size: [reorder in], then conv (+ReLU), [pool], ... with reorders
// only where oneDNN's chosen layouts differ, and the final reorder to plain CHW. Each step reads
// the previous one's output only, so the activations take turns in two buffers (conv1_1's output,
// the largest, is 77 MiB at 640x480).
struct Vgg16Encoder::Plan {
  int width = 0, height = 0;
  memory input, output;  // plain nchw, pointing at the caller's buffers at each run
  memory buffers[2];
  std::vector<std::pair<dnnl::primitive, std::unordered_map<int, memory>>> steps;
};

Vgg16Encoder::Vgg16Encoder(const std::vector<ConvLayer>& layers) : layers_(&layers) {}
Vgg16Encoder::~Vgg16Encoder() = default;
Vgg16Encoder::Vgg16Encoder(Vgg16Encoder&&) noexcept = default;

void Vgg16Encoder::run(const float* chw, int width, int height, std::vector<float>& out) {
  if (width < 16 || height < 16) throw Error(fmt::format("a {}x{} image is too small for VGG16 (16x16 at least)", width, height));
  const dnnl::engine& engine = cpu_engine();
  dnnl::stream stream(engine);
  if (!plan_ || plan_->width != width || plan_->height != height) {
    auto plan = std::make_unique<Plan>();
    plan->width = width;
    plan->height = height;
    memory::dim h = height, w = width, c = 3;
    plan->input = memory({{1, 3, h, w}, dt::f32, tag::nchw}, engine, DNNL_MEMORY_NONE);
    memory current = plan->input;
    std::vector<std::pair<memory, int>> activations;  // each with the buffer it lives in
    std::size_t bytes[2] = {0, 0};
    const auto activation = [&](const memory::desc& md) {
      const int buffer = activations.empty() ? 0 : 1 - activations.back().second;
      bytes[buffer] = std::max(bytes[buffer], md.get_size());
      return activations.emplace_back(memory(md, engine, DNNL_MEMORY_NONE), buffer).first;
    };
    // Moves `current` into the layout `wanted`, where it is not in it already.
    const auto into = [&](const memory::desc& wanted) {
      if (current.get_desc() == wanted) return;
      const memory moved = activation(wanted);
      plan->steps.push_back({dnnl::reorder(current, moved), {{DNNL_ARG_FROM, current}, {DNNL_ARG_TO, moved}}});
      current = moved;
    };
    for (std::size_t i = 0; i < layers_->size(); ++i) {
      const ConvLayer& layer = (*layers_)[i];
      const memory::dim o = layer.out;
      const memory::desc src({1, c, h, w}, dt::f32, tag::any), weights({o, c, 3, 3}, dt::f32, tag::any),
          bias({o}, dt::f32, tag::x), dst({1, o, h, w}, dt::f32, tag::any);
      dnnl::post_ops post;
      if (i + 1 < layers_->size()) post.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
      dnnl::primitive_attr attr;
      attr.set_post_ops(post);
      const dnnl::convolution_forward::primitive_desc pd(
          {dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct, src, weights, bias, dst, {1, 1}, {1, 1},
           {1, 1}},
          attr, engine);
      memory plain_weights({{o, c, 3, 3}, dt::f32, tag::oihw}, engine, const_cast<float*>(layer.weight.data()));
      memory packed(pd.weights_desc(), engine);
      dnnl::reorder(plain_weights, packed).execute(stream, plain_weights, packed);
      memory b({{o}, dt::f32, tag::x}, engine, const_cast<float*>(layer.bias.data()));
      into(pd.src_desc());
      const memory result = activation(pd.dst_desc());
      plan->steps.push_back({dnnl::convolution_forward(pd),
                             {{DNNL_ARG_SRC, current}, {DNNL_ARG_WEIGHTS, packed}, {DNNL_ARG_BIAS, b}, {DNNL_ARG_DST, result}}});
      current = result;
      c = o;
      if (pool_after(int(i))) {
        const memory::desc pooled({1, c, h / 2, w / 2}, dt::f32, tag::any);
        const dnnl::pooling_forward::primitive_desc pool(
            {dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max, current.get_desc(), pooled, {2, 2}, {2, 2},
             {0, 0}, {0, 0}},
            engine);
        const memory result_pooled = activation(pool.dst_desc());
        plan->steps.push_back({dnnl::pooling_forward(pool), {{DNNL_ARG_SRC, current}, {DNNL_ARG_DST, result_pooled}}});
        current = result_pooled;
        h /= 2;
        w /= 2;
      }
    }
    // The last step writes the caller's buffer in plain CHW (a reorder, unless conv5_3 is plain already).
    plan->output = memory({{1, c, h, w}, dt::f32, tag::nchw}, engine, DNNL_MEMORY_NONE);
    if (current.get_desc() == plan->output.get_desc())
      plan->steps.back().second[DNNL_ARG_DST] = plan->output;
    else
      plan->steps.push_back({dnnl::reorder(current, plan->output), {{DNNL_ARG_FROM, current}, {DNNL_ARG_TO, plan->output}}});
    for (int b = 0; b < 2; ++b)
      plan->buffers[b] = memory({{memory::dim(bytes[b] / sizeof(float))}, dt::f32, tag::x}, engine);
    for (auto& [m, buffer] : activations) m.set_data_handle(plan->buffers[buffer].get_data_handle());
    stream.wait();
    plan_ = std::move(plan);
  }
  const std::size_t size = std::size_t(512) * output_size(height) * output_size(width);
  out.resize(size);
  plan_->input.set_data_handle(const_cast<float*>(chw));
  plan_->output.set_data_handle(out.data());
  for (auto& [primitive, args] : plan_->steps) primitive.execute(stream, args);
  stream.wait();
}

int patch_grid(int map_size, int patch_size, int stride) {
  return map_size < patch_size ? 0 : (map_size - patch_size) / stride + 1;
}

const VladOutputs& VladPooling::run(const PatchNetVladWeights& weights, const std::vector<float>& conv5, int width,
                                    int height, const std::vector<int>& patch_sizes, const std::vector<int>& strides) {
  const int K = weights.clusters, C = weights.dim;
  const std::size_t N = std::size_t(width) * height, KC = std::size_t(K) * C;
  // x = F.normalize(conv5_3, dim=channels)
  std::vector<float>& x = x_;
  x = conv5;
  normalize_columns(x.data(), C, N);
  VladOutputs& out = out_;
  // soft_assign = softmax over clusters of the 1x1 conv
  std::vector<float>& a = out.soft_assign;
  a.resize(std::size_t(K) * N);
  gemm_nn(K, int(N), C, weights.assign.data(), x.data(), a.data());
  for (std::size_t n = 0; n < N; ++n) {
    if (!weights.assign_bias.empty())
      for (int k = 0; k < K; ++k) a[k * N + n] += weights.assign_bias[k];
    float top = a[n];
    for (int k = 1; k < K; ++k) top = std::max(top, a[k * N + n]);
    float sum = 0;
    for (int k = 0; k < K; ++k) sum += (a[k * N + n] = std::exp(a[k * N + n] - top));
    for (int k = 0; k < K; ++k) a[k * N + n] /= sum;
  }
  // The residuals R[k, c, n] = (x[c, n] - centroids[k, c]) * a[k, n], summed for the global VLAD;
  // their integral image I (cumsum along w, then h, each accumulated in double and stored as
  // float32, as PyTorch's CPU cumsum does), zero-padded to (h + 1) x (w + 1).
  const int W1 = width + 1;
  const std::size_t plane = std::size_t(height + 1) * W1;
  const bool local = !patch_sizes.empty();
  std::vector<float>& integral = integral_;
  integral.resize(local ? KC * plane : 0);
  out.global.resize(KC);
  std::vector<float>& r = residuals_;
  r.resize(N);
  for (int k = 0; k < K; ++k)
    for (int c = 0; c < C; ++c) {
      const float centroid = weights.centroids[std::size_t(k) * C + c];
      const float* xc = &x[c * N];
      const float* ak = &a[k * N];
      double sum = 0;
      for (std::size_t n = 0; n < N; ++n) sum += r[n] = (xc[n] - centroid) * ak[n];
      out.global[std::size_t(k) * C + c] = static_cast<float>(sum);
      if (!local) continue;
      float* I = &integral[(std::size_t(k) * C + c) * plane];
      std::fill_n(I, W1, 0.0f);  // the padding: the buffer may hold another image's values
      for (int i = 0; i < height; ++i) {
        I[(i + 1) * W1] = 0;
        double row = 0;
        for (int j = 0; j < width; ++j) I[(i + 1) * W1 + j + 1] = static_cast<float>(row += r[std::size_t(i) * width + j]);
      }
      for (int j = 1; j < W1; ++j) {
        double column = 0;
        for (int i = 1; i <= height; ++i) I[i * W1 + j] = static_cast<float>(column += I[i * W1 + j]);
      }
    }
  normalize_vlad(out.global.data(), K, C, 1);

  out.local.resize(patch_sizes.size());
  for (std::size_t s = 0; s < patch_sizes.size(); ++s) {
    const int P = patch_sizes[s], stride = strides[s];
    const int hout = patch_grid(height, P, stride), wout = patch_grid(width, P, stride);
    const std::size_t count = std::size_t(hout) * wout;
    std::vector<float>& v = out.local[s];
    v.resize(KC * count);
    const float area = static_cast<float>(P * P);
    // The depthwise 2x2 conv with weights [[1, -1], [-1, 1]] and dilation P, then / P².
    for (std::size_t kc = 0; kc < KC; ++kc) {
      const float* I = &integral[kc * plane];
      float* row = v.data() + kc * count;  // v is empty for a patch larger than the map
      for (int i = 0; i < hout; ++i)
        for (int j = 0; j < wout; ++j) {
          const float* top = I + std::size_t(i * stride) * W1 + j * stride;
          const float* bottom = top + std::size_t(P) * W1;
          row[i * wout + j] = (top[0] - top[P] - bottom[0] + bottom[P]) / area;
        }
    }
    normalize_vlad(v.data(), K, C, count);
  }
  return out;
}

void wpca_project(const PatchNetVladWeights& weights, const float* v, int count, float* y) {
  const int D = weights.num_pcs, KC = weights.clusters * weights.dim;
  if (count == 0) return;  // a patch size larger than the map: no patches (sgemm refuses empty matrices)
  gemm_nn(D, count, KC, weights.wpca_weight.data(), v, y);
  for (int d = 0; d < D; ++d)
    for (int p = 0; p < count; ++p) y[std::size_t(d) * count + p] += weights.wpca_bias[d];
  normalize_columns(y, D, count);
}

}  // namespace fmloc
