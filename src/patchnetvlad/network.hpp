#pragma once
// The Patch-NetVLAD network as the official code runs it (patchnetvlad/models/models_generic.py,
// patchnetvlad.py): VGG16 features[:-2], PatchNetVLAD (or NetVLAD) pooling and the WPCA layer, in
// float32, shape for shape (README of testdata/patchnetvlad, section 7).
#include <memory>
#include <vector>

#include "io/torch_checkpoint.hpp"

namespace fmloc {

// One 3x3 convolution of the encoder.
struct ConvLayer {
  int out = 0, in = 0;
  std::vector<float> weight;  // [out, in, 3, 3]
  std::vector<float> bias;    // [out]
};

// A model's weights by their state_dict names (get_model with append_pca_layer).
struct PatchNetVladWeights {
  std::vector<ConvLayer> encoder;      // encoder.{0,2,5,...,28}: conv1_1 ... conv5_3
  int clusters = 0, dim = 0, num_pcs = 0;
  std::vector<float> centroids;        // pool.centroids [clusters, dim]
  std::vector<float> assign;           // pool.conv.weight [clusters, dim]
  std::vector<float> assign_bias;      // pool.conv.bias [clusters] (vladv2), or empty
  std::vector<float> wpca_weight;      // WPCA.0.weight [num_pcs, clusters * dim]
  std::vector<float> wpca_bias;        // WPCA.0.bias [num_pcs]
};

// Geometry from the shapes; throws fmloc::Error naming the checkpoint and the tensor whose shape
// does not fit VGG16 + Patch-NetVLAD + WPCA.
PatchNetVladWeights patchnetvlad_weights(const TorchCheckpoint& checkpoint, const std::string& name);

// VGG16 conv1_1 ... conv5_3 (pre-ReLU; ReLU after every other conv, 2x2/2 max pools, floor) on
// oneDNN convolutions. The primitives and buffers of the last input size are kept.
class Vgg16Encoder {
 public:
  explicit Vgg16Encoder(const std::vector<ConvLayer>& layers);
  ~Vgg16Encoder();
  Vgg16Encoder(Vgg16Encoder&&) noexcept;

  // chw: 3 x height x width. Writes conv5_3, 512 x (height / 16) x (width / 16), to out.
  void run(const float* chw, int width, int height, std::vector<float>& out);
  static int output_size(int input_size) { return input_size / 16; }

 private:
  struct Plan;
  const std::vector<ConvLayer>* layers_;
  std::unique_ptr<Plan> plan_;
};

// The pooling's outputs before WPCA, kept for the tests of each step.
struct VladOutputs {
  std::vector<float> soft_assign;  // [clusters, h * w]
  std::vector<float> global;       // [clusters * dim], normalised
  // Per patch size: [clusters * dim, patches], each column normalised (patch p = i * wout + j).
  std::vector<std::vector<float>> local;
};

// PatchNetVLAD.forward on conv5_3 [dim, height, width]: the global VLAD and, for each patch size
// and stride, the patch VLADs from the integral image of the residuals. It keeps its buffers from
// one image to the next (about 0.5 GB for a 640 x 480 image: fresh memory is slow to touch).
class VladPooling {
 public:
  // The outputs stay valid until the next run.
  const VladOutputs& run(const PatchNetVladWeights& weights, const std::vector<float>& conv5, int width, int height,
                         const std::vector<int>& patch_sizes, const std::vector<int>& strides);

 private:
  VladOutputs out_;
  std::vector<float> x_, integral_, residuals_;
};

// Patches of one size and stride on a height x width map: (height - size) / stride + 1 rows, and so on.
int patch_grid(int map_size, int patch_size, int stride);

// get_pca_encoding: y = W v + b for every column of v [clusters * dim, count], then each y
// normalised; writes [num_pcs, count].
void wpca_project(const PatchNetVladWeights& weights, const float* v, int count, float* y);

}  // namespace fmloc
