#include "descriptor/describer.hpp"

#include <fmt/format.h>

#include <cmath>

#include "descriptor/embedding_math.hpp"
#include "fmloc/core.hpp"

namespace fmloc {

Describer::Describer(SceneEncoder& encoder, RoomProposer& proposer, std::vector<std::string> labels,
                     Matrix label_embeddings, std::map<std::string, std::vector<float>> room_embeddings,
                     DescriberSettings settings)
    : encoder_(encoder),
      proposer_(proposer),
      labels_(std::move(labels)),
      label_embeddings_(std::move(label_embeddings)),
      room_embeddings_(std::move(room_embeddings)),
      settings_(std::move(settings)) {
  if (labels_.empty()) throw Error("describer: the object label list is empty");
  if (label_embeddings_.rows != static_cast<int>(labels_.size()))
    throw Error(fmt::format("describer: {} labels but {} label embeddings", labels_.size(), label_embeddings_.rows));
  if (settings_.top_k < 1) throw Error(fmt::format("top-k must be at least 1, not {}", settings_.top_k));
  // Fails now, not after the first batch, for a prompt asking for more objects than an image gets.
  const int shown = std::min<int>(settings_.top_k, static_cast<int>(labels_.size()));
  fill_room_prompt(settings_.room_prompt_template, std::span(labels_).first(shown));
}

RoomRequest Describer::room_request(std::span<const float> cosines) const {
  RoomRequest request;
  request.objects = top_k(label_scores(cosines, encoder_.logit_scale_exp()), settings_.top_k);
  for (const ObjectScore& object : request.objects) request.object_labels.push_back(labels_[object.label]);
  request.prompt = fill_room_prompt(settings_.room_prompt_template, request.object_labels);
  return request;
}

void Describer::add_missing_room_embeddings(const std::vector<std::vector<std::string>>& candidates) {
  std::vector<std::string> missing;
  for (const auto& list : candidates)
    for (const std::string& room : list)
      if (!room_embeddings_.contains(room) && std::ranges::find(missing, room) == missing.end()) missing.push_back(room);
  if (missing.empty()) return;
  const Matrix embeddings = encoder_.encode_labels(missing, settings_.prompt_template);
  for (std::size_t i = 0; i < missing.size(); ++i)
    room_embeddings_.emplace(missing[i], unit_vector({embeddings.row(static_cast<int>(i)), static_cast<std::size_t>(embeddings.cols)}));
}

std::vector<FrameDescription> Describer::describe(std::span<const ImageInput> frames) {
  return describe_encoded(encoder_.encode_frames(frames));
}

std::vector<FrameDescription> Describer::describe_encoded(const Matrix& images) {
  const Matrix image_label_cosines = cosines(images, label_embeddings_);
  std::vector<RoomRequest> requests;
  requests.reserve(images.rows);
  for (int f = 0; f < images.rows; ++f)
    requests.push_back(room_request({image_label_cosines.row(f), static_cast<std::size_t>(image_label_cosines.cols)}));
  const std::vector<std::vector<std::string>> candidates = proposer_.propose(requests);
  if (candidates.size() != requests.size())
    throw Error(fmt::format("room proposer {} answered {} of {} requests", proposer_.identity(), candidates.size(),
                            requests.size()));
  add_missing_room_embeddings(candidates);

  std::vector<FrameDescription> out(images.rows);
  for (int f = 0; f < images.rows; ++f) {
    FrameDescription& d = out[f];
    d.image_embedding.assign(images.row(f), images.row(f) + images.cols);
    d.cosines.assign(image_label_cosines.row(f), image_label_cosines.row(f) + image_label_cosines.cols);
    d.room_candidates = candidates[f];
    // Grounding: the candidate CLIP finds most similar to the image; ties to the proposer's order.
    double best = -INFINITY;
    for (const std::string& room : d.room_candidates)
      if (const double score = dot(d.image_embedding, room_embeddings_.at(room)); score > best) {
        best = score;
        d.room = room;
      }
  }
  return out;
}

}  // namespace fmloc
