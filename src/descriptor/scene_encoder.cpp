#include "descriptor/scene_encoder.hpp"

#include <fmt/format.h>

#include "fmloc/core.hpp"

namespace fmloc {

void SceneEncoder::prepare_frame(const Image&, float*) const {
  throw Error(identity() + " reads no images: it has nothing to prepare");
}

Matrix SceneEncoder::encode_prepared(Matrix&) { throw Error(identity() + " reads no images: it encodes frames by name"); }

Matrix cosines(const Matrix& image_embeddings, const Matrix& label_embeddings) {
  if (image_embeddings.cols != label_embeddings.cols)
    throw Error(fmt::format("cosines: image embeddings of dimension {} against label embeddings of dimension {}",
                            image_embeddings.cols, label_embeddings.cols));
  Matrix out(image_embeddings.rows, label_embeddings.rows);
  for (int i = 0; i < image_embeddings.rows; ++i)
    for (int l = 0; l < label_embeddings.rows; ++l) {
      const float* a = image_embeddings.row(i);
      const float* b = label_embeddings.row(l);
      double dot = 0;  // in double: the same cosine whatever the summation order of a BLAS would be
      for (int d = 0; d < image_embeddings.cols; ++d) dot += double(a[d]) * b[d];
      out.row(i)[l] = static_cast<float>(dot);
    }
  return out;
}

}  // namespace fmloc
