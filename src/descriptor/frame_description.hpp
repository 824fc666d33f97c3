#pragma once
// What FM-Loc computes for an image once, and from which its descriptor follows for any active
// label list: the image embedding, the raw cosine per object label and the room label.
#include <string>
#include <vector>

namespace fmloc {

struct FrameDescription {
  std::vector<float> image_embedding;        // embedding_dim values
  std::vector<float> cosines;                // one per object label, in label order
  std::string room;                          // the room label chosen, "" = none
  std::vector<std::string> room_candidates;  // what the proposer offered, in its order
  bool operator==(const FrameDescription&) const = default;
};

}  // namespace fmloc
