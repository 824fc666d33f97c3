#include "map/map_labels.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "fmloc/core.hpp"

namespace fmloc {

std::vector<std::string> label_texts(const std::vector<MapLabel>& labels) {
  std::vector<std::string> out;
  out.reserve(labels.size());
  for (const MapLabel& label : labels) out.push_back(label.text);
  return out;
}

Matrix embedding_matrix(const std::vector<MapLabel>& labels, int dim) {
  Matrix m(static_cast<int>(labels.size()), dim);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i].embedding.size() != static_cast<std::size_t>(dim))
      throw Error(fmt::format("label \"{}\": embedding of {} values, the map's dimension is {}", labels[i].text,
                              labels[i].embedding.size(), dim));
    std::ranges::copy(labels[i].embedding, m.row(static_cast<int>(i)));
  }
  return m;
}

std::map<std::string, std::vector<float>> embeddings_by_text(const std::vector<MapLabel>& labels) {
  std::map<std::string, std::vector<float>> out;
  for (const MapLabel& label : labels) out.emplace(label.text, label.embedding);
  return out;
}

std::vector<MapLabel> encode_map_labels(SceneEncoder& encoder, const std::vector<std::string>& texts,
                                        const std::string& prompt_template) {
  const Matrix embeddings = encoder.encode_labels(texts, prompt_template);
  std::vector<MapLabel> out;
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const float* row = embeddings.row(static_cast<int>(i));
    out.push_back({texts[i], std::vector<float>(row, row + embeddings.cols)});
  }
  return out;
}

}  // namespace fmloc
