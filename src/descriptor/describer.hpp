#pragma once
// Turns frames into FrameDescriptions (paper, section III-A): encodes the images, scores them
// against every object label, asks the room proposer about each image's top-k objects and grounds
// the proposed rooms in the image with CLIP, keeping the best.
#include <map>
#include <span>
#include <string>
#include <vector>

#include "descriptor/frame_description.hpp"
#include "descriptor/room_proposer.hpp"
#include "descriptor/scene_encoder.hpp"

namespace fmloc {

struct DescriberSettings {
  std::string prompt_template = std::string(kDefaultPrompt);        // CLIP prompt of object and room labels
  std::string room_prompt_template = std::string(kDefaultRoomPrompt);  // what the proposer is asked
  int top_k = kDefaultTopK;
};

class Describer {
 public:
  // labels and label_embeddings (a row each) are the object list; room_embeddings the room text
  // embeddings already known (unit vectors), to which the rooms proposed later are added. Throws
  // fmloc::Error for settings that cannot work (a room prompt asking for more objects than top_k).
  Describer(SceneEncoder& encoder, RoomProposer& proposer, std::vector<std::string> labels, Matrix label_embeddings,
            std::map<std::string, std::vector<float>> room_embeddings, DescriberSettings settings);

  std::vector<FrameDescription> describe(std::span<const ImageInput> frames);
  // The same for frames the encoder has encoded already (a row each).
  std::vector<FrameDescription> describe_encoded(const Matrix& images);

  // The room prompt an image with these cosines gets, and its top-k: what the proposer is asked.
  RoomRequest room_request(std::span<const float> cosines) const;

  const std::map<std::string, std::vector<float>>& room_embeddings() const { return room_embeddings_; }

 private:
  void add_missing_room_embeddings(const std::vector<std::vector<std::string>>& candidates);

  SceneEncoder& encoder_;
  RoomProposer& proposer_;
  std::vector<std::string> labels_;
  Matrix label_embeddings_;
  std::map<std::string, std::vector<float>> room_embeddings_;
  DescriberSettings settings_;
};

}  // namespace fmloc
