#pragma once
// CLIP as FM-Loc's vision-language model: unit image and prompt embeddings, so that their dot
// products are CLIP's cosines.
#include <filesystem>
#include <string>
#include <utility>

#include "descriptor/scene_encoder.hpp"
#include "fmloc/clip.hpp"

namespace fmloc {

class ClipSceneEncoder : public SceneEncoder {
 public:
  // Loads the model folder (see ClipModel::load) and hashes its files for identity().
  ClipSceneEncoder(const std::filesystem::path& model_dir, const ClipOptions& options);

  // "clip sha256:<hex>": the digest of the weight, config, preprocessor and tokenizer files, so a
  // model keeps its identity when its folder moves and loses it when any of them changes.
  std::string identity() const override { return identity_; }
  int embedding_dim() const override { return model_.geometry().embed_dim; }
  float logit_scale_exp() const override { return model_.logit_scale_exp(); }
  bool reads_image_files() const override { return true; }
  int batch_size() const override { return batch_size_; }
  Matrix encode_labels(std::span<const std::string> labels, std::string_view prompt_template) override;
  Matrix encode_frames(std::span<const ImageInput> frames) override;
  int input_floats() const override;
  std::uint64_t max_image_pixels() const override { return max_image_pixels_; }
  void prepare_frame(const Image& decoded, float* input) const override;
  Matrix encode_prepared(Matrix& inputs) override;

  ClipModel& model() { return model_; }

 private:
  ClipSceneEncoder(std::pair<ClipModel, std::string> loaded, const ClipOptions& options);

  ClipModel model_;
  int batch_size_;
  std::uint64_t max_image_pixels_;
  std::string identity_;
};

}  // namespace fmloc
