#pragma once
// A map opened for new images: the map in memory, the model it was built with, and a describer
// that describes images exactly as the map's frames were described.
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "descriptor/describer.hpp"
#include "descriptor/room_proposer.hpp"
#include "descriptor/scene_encoder.hpp"
#include "llm/openai_client.hpp"
#include "localize/map_matcher.hpp"
#include "map/room_embeddings.hpp"

namespace fmloc {

struct MapQueries {
  LoadedMap map;
  std::unique_ptr<MapStore> answer_store;  // open only for a language-model proposer
  std::unique_ptr<AnswerCache> answers;
  std::unique_ptr<SceneEncoder> encoder;
  std::unique_ptr<RoomProposer> proposer;
  std::unique_ptr<Describer> describer;
  std::unique_ptr<RoomEmbedder> rooms;

  // model replaces the map's recorded model source (a moved folder); its identity must be the
  // map's. Throws fmloc::Error naming the map or the model.
  // A map with a language-model proposer is also opened for writing, to cache its answers; llm_url
  // replaces the server the proposer was recorded with.
  static MapQueries open(LoadedMap map, const std::optional<std::string>& model, const ClipOptions& options,
                         const std::optional<std::string>& llm_url = std::nullopt,
                         const std::optional<std::string>& embed_url = std::nullopt);

  // The sequence, with its images required when the encoder reads files.
  Sequence read(const std::filesystem::path& dir, bool require_poses) const;
  // Describes the frames in the encoder's batches; on_progress(done, total, seconds) after each.
  std::vector<FrameDescription> describe(std::span<const Frame> frames,
                                         const std::function<void(int, int, double)>& on_progress = {});
  // e(room) of a description's room label for eq. 4 (empty for none).
  std::vector<float> room_embedding(const FrameDescription& description) const;
  // The same by label, for MapMatcher.
  RoomEmbedding room_embedder() const;
};

}  // namespace fmloc
