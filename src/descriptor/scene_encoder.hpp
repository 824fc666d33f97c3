#pragma once
// What FM-Loc needs of a vision-language model: embeddings of images and of label prompts whose
// dot products are the cosines CLIP gives between an image and "a photo of a {label}". CLIP is one
// (ClipSceneEncoder); the synthetic world's simulated sensor is another, so that the descriptor,
// map, matching and evaluation code runs unchanged on both.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "features/local_scores.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/image.hpp"
#include "fmloc/sequence.hpp"
#include "image/image.hpp"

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
  // One row per frame. Throws fmloc::Error naming the frame (its file) for an image it cannot use.
  virtual Matrix encode_frames(std::span<const ImageInput> frames) = 0;

  // encode_frames in two steps, so that a caller can decode and prepare the next frames on another
  // thread while the encoder runs: input_floats() values per frame (0 for an encoder that reads no
  // images, which has only encode_frames), written by prepare_frame from the image decoded with at
  // most max_image_pixels() pixels (safe to call from several threads, beside encode_prepared),
  // then encoded by encode_prepared a row per frame, which gives what encode_frames gives for the
  // same frames and hands `inputs` back unchanged, for reuse.
  virtual int input_floats() const { return 0; }
  virtual std::uint64_t max_image_pixels() const { return 0; }
  virtual void prepare_frame(const Image& decoded, float* input) const;
  virtual Matrix encode_prepared(Matrix& inputs);

  // S_pat of query frames against reference frames, both by name, for an encoder that simulates
  // local features as well (the synthetic world); null for one whose frames' local features come
  // from their images (ORB, features/local_features.hpp).
  virtual std::unique_ptr<LocalScores> simulated_local_scores(std::span<const std::string> queries,
                                                              std::span<const std::string> references) const {
    return nullptr;
  }
};

// image_embeddings · label_embeddingsᵀ: [frames, labels] cosines.
Matrix cosines(const Matrix& image_embeddings, const Matrix& label_embeddings);

}  // namespace fmloc
