#pragma once
// What FM-Loc needs of a vision-language model: embeddings of images and of label prompts whose
// dot products are the cosines CLIP gives between an image and "a photo of a {label}". CLIP is one
// (ClipSceneEncoder); the synthetic world's simulated sensor is another, so that the descriptor,
// map, matching and evaluation code runs unchanged on both.
#include <span>
#include <string>
#include <string_view>

#include "fmloc/clip.hpp"
#include "sequence/sequence.hpp"

namespace fmloc {

class SceneEncoder {
 public:
  virtual ~SceneEncoder() = default;

  // What produced the numbers, recorded in a map: descriptors of two encoders with different
  // identities must not be compared.
  virtual std::string identity() const = 0;
  virtual int embedding_dim() const = 0;
  // exp(logit_scale): the softmax of the label scores runs over logit_scale_exp * cosine.
  virtual float logit_scale_exp() const = 0;
  // false when frames need no image file (the simulator knows its frames by name).
  virtual bool reads_image_files() const = 0;
  // How many frames encode_frames takes at once to best effect; callers batch by it.
  virtual int batch_size() const = 0;

  // One row per label: the embedding of prompt_template filled with the label ("a photo of a {}").
  virtual Matrix encode_labels(std::span<const std::string> labels, std::string_view prompt_template) = 0;
  // One row per frame. Throws fmloc::Error naming the frame's file for an image it cannot use.
  virtual Matrix encode_frames(std::span<const Frame> frames) = 0;
};

// image_embeddings · label_embeddingsᵀ: [frames, labels] cosines.
Matrix cosines(const Matrix& image_embeddings, const Matrix& label_embeddings);

}  // namespace fmloc
