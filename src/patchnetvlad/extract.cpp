// PatchNetVladExtractor and write_patchnetvlad_features: feature_extract.py's features and files.
#include <fmt/format.h>

#include <chrono>
#include <mutex>
#include <set>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "image/image_input.hpp"
#include "io/npy.hpp"
#include "io/parallel.hpp"
#include "io/torch_checkpoint.hpp"
#include "patchnetvlad/network.hpp"
#include "patchnetvlad/preprocess.hpp"

namespace fmloc {

struct PatchNetVladExtractor::Impl {
  PatchNetVladConfig config;
  PatchNetVladExtractOptions options;
  PatchNetVladWeights weights;
  std::mutex mutex;  // one extraction at a time: the encoder keeps its primitives and buffers
  Vgg16Encoder encoder{weights.encoder};
  PatchNetVladInput input;
  std::vector<float> conv5;
  VladPooling pooling;
};

PatchNetVladExtractor::PatchNetVladExtractor(const std::filesystem::path& checkpoint, const PatchNetVladConfig& config,
                                             const PatchNetVladExtractOptions& options)
    : impl_(std::make_unique<Impl>()) {
  config.check();
  if (config.pooling != "patchnetvlad" && config.pooling != "netvlad")
    throw Error(fmt::format("[global_params] pooling = {}: extraction knows patchnetvlad and netvlad", printable(config.pooling)));
  options.check();
  impl_->config = config;
  impl_->options = options;
  impl_->weights = patchnetvlad_weights(TorchCheckpoint(checkpoint), checkpoint.string());
  if (impl_->weights.num_pcs != config.num_pcs)
    throw Error(fmt::format("{}: WPCA.0.weight has {} outputs, but the configuration's num_pcs is {}",
                            printable(checkpoint.string()), impl_->weights.num_pcs, config.num_pcs));
}

PatchNetVladExtractor::~PatchNetVladExtractor() = default;
PatchNetVladExtractor::PatchNetVladExtractor(PatchNetVladExtractor&&) noexcept = default;
PatchNetVladExtractor& PatchNetVladExtractor::operator=(PatchNetVladExtractor&&) noexcept = default;

const PatchNetVladConfig& PatchNetVladExtractor::config() const { return impl_->config; }

PatchNetVladFeatures PatchNetVladExtractor::extract(const ImageInput& image) const {
  Impl& m = *impl_;
  const Image decoded = decode_input(image, m.options.max_image_pixels);
  const std::lock_guard lock(m.mutex);
  set_compute_threads(m.options.threads);
  patchnetvlad_normalize(patchnetvlad_resized(decoded, m.config.resize_width, m.config.resize_height, image.name()),
                         m.input);
  m.encoder.run(m.input.chw.data(), m.input.width, m.input.height, m.conv5);
  const bool patches = m.config.pooling == "patchnetvlad";
  const VladOutputs& vlad =
      m.pooling.run(m.weights, m.conv5, Vgg16Encoder::output_size(m.input.width), Vgg16Encoder::output_size(m.input.height),
                        patches ? m.config.patch_sizes : std::vector<int>{}, m.config.strides);
  PatchNetVladFeatures features;
  features.global.resize(m.weights.num_pcs);
  wpca_project(m.weights, vlad.global.data(), 1, features.global.data());
  for (const std::vector<float>& local : vlad.local) {
    const int count = static_cast<int>(local.size() / (std::size_t(m.weights.clusters) * m.weights.dim));
    wpca_project(m.weights, local.data(), count, features.patches.emplace_back(std::size_t(m.weights.num_pcs) * count).data());
  }
  return features;
}

void write_patchnetvlad_features(const PatchNetVladExtractor& extractor, const std::vector<std::filesystem::path>& images,
                                 const std::filesystem::path& out, const ProgressCallback& progress) {
  const PatchNetVladConfig& config = extractor.config();
  std::set<std::string> stems;  // the official code silently overwrites one image's patch files with another's
  for (const std::filesystem::path& image : images)
    if (config.pooling == "patchnetvlad" && !stems.insert(image.stem().string()).second)
      throw Error(fmt::format("two images named {}: their patch feature files would be the same", printable(image.stem().string())));
  std::filesystem::create_directories(out);
  const auto start = std::chrono::steady_clock::now();
  const auto num_pcs = static_cast<std::uint64_t>(config.num_pcs);
  std::vector<float> global;
  global.reserve(images.size() * num_pcs);
  for (std::size_t i = 0; i < images.size(); ++i) {
    const PatchNetVladFeatures features = extractor.extract(ImageInput(images[i], images[i].string()));
    global.insert(global.end(), features.global.begin(), features.global.end());
    for (std::size_t s = 0; s < features.patches.size(); ++s) {
      const std::vector<float>& patches = features.patches[s];
      write_npy(out / fmt::format("patchfeats_psize{}_{}.npy", config.patch_sizes[s], images[i].stem().string()),
                NpyDtype{'f', 4}, {num_pcs, patches.size() / num_pcs}, std::span<const float>(patches));
    }
    const int done = static_cast<int>(i + 1);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (progress && !progress({Progress::Step::Describe, done, int(images.size()), done, seconds}))
      throw Cancelled(fmt::format("patchnetvlad extract: stopped after {} of {} images", done, images.size()));
  }
  write_npy(out / "globalfeats.npy", NpyDtype{'f', 4}, {images.size(), num_pcs}, std::span<const float>(global));
}

}  // namespace fmloc
