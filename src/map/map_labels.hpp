#pragma once
// A map's labels (MapLabel lists) in the shapes the descriptor stage takes.
#include <map>
#include <string>
#include <vector>

#include "descriptor/scene_encoder.hpp"
#include "fmloc/clip.hpp"
#include "map/map_store.hpp"

namespace fmloc {

std::vector<std::string> label_texts(const std::vector<MapLabel>& labels);
// One row per label; throws fmloc::Error for an embedding that is not of dimension dim.
Matrix embedding_matrix(const std::vector<MapLabel>& labels, int dim);
std::map<std::string, std::vector<float>> embeddings_by_text(const std::vector<MapLabel>& labels);
// The labels with the encoder's embeddings of their prompts.
std::vector<MapLabel> encode_map_labels(SceneEncoder& encoder, const std::vector<std::string>& texts,
                                        const std::string& prompt_template);

}  // namespace fmloc
