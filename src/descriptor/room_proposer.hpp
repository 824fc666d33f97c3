#pragma once
// The room stage of FM-Loc (paper, section III-A): a proposer offers room labels for what an image
// shows, CLIP then grounds them in the image and keeps the best one. The paper's proposer is GPT-3,
// completing a prompt built from the top-5 objects; a language-model backend implements
// RoomProposer the same way. The built-in VocabularyRoomProposer needs nothing but the CLIP model.
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/descriptor.hpp"

namespace fmloc {

// Throws fmloc::Error for a {lN} beyond the labels given, or a template that names no objects.
std::string fill_room_prompt(std::string_view prompt_template, std::span<const std::string> object_labels);

// What a proposer is asked about one image.
struct RoomRequest {
  std::vector<ObjectScore> objects;         // the image's top-k, best first
  std::vector<std::string> object_labels;   // their label texts, in the same order
  std::string prompt;                       // the room prompt filled with them
};

class RoomProposer {
 public:
  virtual ~RoomProposer() = default;
  // What proposed the rooms, recorded in a map: "built-in vocabulary ...", a server and model.
  virtual std::string identity() const = 0;
  // Room label candidates per request, best first, distinct; empty when it has none. Batched so
  // that a server backend can keep several requests in flight.
  virtual std::vector<std::vector<std::string>> propose(std::span<const RoomRequest> requests) = 0;
};

// The identity of a VocabularyRoomProposer.
std::string vocabulary_proposer_identity(std::size_t vocabulary_size, int candidates);

// Ranks a room vocabulary by how well each room's text embedding matches the detected objects:
// sum over the objects of s(l) * e(room) · e(l), and offers the best `candidates`; equal ranks
// keep vocabulary order.
class VocabularyRoomProposer : public RoomProposer {
 public:
  // vocabulary_embeddings has a row per vocabulary label, label_embeddings one per object label
  // (the label ids of RoomRequest::objects), of one dimension. source names the vocabulary's file.
  VocabularyRoomProposer(std::vector<std::string> vocabulary, Matrix vocabulary_embeddings,
                         Matrix label_embeddings, int candidates, const std::string& source);

  std::string identity() const override { return vocabulary_proposer_identity(vocabulary_.size(), candidates_); }
  std::vector<std::vector<std::string>> propose(std::span<const RoomRequest> requests) override;

 private:
  std::vector<std::string> vocabulary_;
  Matrix room_label_dots_;  // [vocabulary, labels]: e(room) · e(label)
  int candidates_;
};

}  // namespace fmloc
