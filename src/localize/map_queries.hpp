#pragma once
// A map opened for new images: the map, the model it was built with, and a describer that
// describes images exactly as the map's frames were described. Server answers (rooms from a
// language model, room embeddings from an embedding server) are looked up in the map's stored ones
// and then in the caller's cache, where new ones go: the map file is never written.
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "descriptor/describer.hpp"
#include "descriptor/room_proposer.hpp"
#include "descriptor/scene_encoder.hpp"
#include "localize/map_matcher.hpp"
#include "map/answer_cache.hpp"
#include "map/room_embeddings.hpp"

namespace fmloc {

// The servers a map names, as the caller confirms them: where they are now (the URL recorded in
// the map, or another), and the deadline of a request. Unconfirmed servers are never contacted.
struct MapServers {
  std::optional<std::string> llm_url, embedding_url;
  double deadline_s = HttpOptions{}.deadline_s;
};

class MapQueries {
 public:
  // encoder must be the map's model (its identity checked by the caller); cache holds the answers
  // the map does not store.
  MapQueries(std::shared_ptr<const LoadedMap> map, std::unique_ptr<SceneEncoder> encoder,
             std::unique_ptr<AnswerCache> cache, const MapServers& servers);

  const LoadedMap& map() const { return *map_; }
  const std::shared_ptr<const LoadedMap>& shared_map() const { return map_; }
  const SceneEncoder& encoder() const { return *encoder_; }

  // Describes the frames in the encoder's batches, from the first frame on; on_progress(done,
  // total, seconds) after each batch, false stops (fmloc::Cancelled). Calls from several threads
  // take turns.
  std::vector<FrameDescription> describe(std::span<const ImageInput> frames,
                                         const std::function<bool(int, int, double)>& on_progress = {});
  // e(room) of a description's room label for eq. 4 (empty for none). Thread safe.
  std::vector<float> room_embedding(const FrameDescription& description);
  // The same by label, for MapMatcher.
  RoomEmbedding room_embedder();
  // One row per text: the encoder's embedding of prompt_template filled with it. Calls from several
  // threads take turns with describe.
  Matrix encode_texts(std::span<const std::string> texts, std::string_view prompt_template);

 private:
  std::shared_ptr<const LoadedMap> map_;
  std::unique_ptr<SceneEncoder> encoder_;
  std::unique_ptr<AnswerCache> cache_;
  LayeredAnswerCache answers_;
  std::unique_ptr<RoomProposer> proposer_;
  std::unique_ptr<Describer> describer_;
  std::unique_ptr<RoomEmbedder> rooms_;
  std::mutex mutex_;  // the describer's room embeddings grow as rooms are proposed
};

}  // namespace fmloc
