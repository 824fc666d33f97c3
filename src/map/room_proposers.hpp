#pragma once
// The room proposer a map's settings name: the built-in vocabulary proposer, or a language model
// (settings.room_proposer_options) that falls back to it for images none of whose answers names a
// room. Answers are cached in the map file, so a second run sends no request and works offline.
#include <memory>
#include <string>
#include <vector>

#include "descriptor/room_proposer.hpp"
#include "llm/llm_room_proposer.hpp"
#include "map/map_store.hpp"

namespace fmloc {

// The server answers cached in a map file.
class MapAnswerCache : public AnswerCache {
 public:
  explicit MapAnswerCache(MapStore& store) : store_(store) {}
  std::optional<std::string> get(const std::string& key) override { return store_.cached_answer(key); }
  void put(const std::string& key, const std::string& value) override { store_.put_cached_answer(key, value); }

 private:
  MapStore& store_;
};

// Records a language-model proposer in the settings (its options as JSON and its identity);
// without one the settings name the built-in proposer.
void set_llm_proposer(MapSettings& settings, const LlmRoomProposerOptions& options);
bool uses_llm_proposer(const MapSettings& settings);
// The recorded options; base_url replaced when given (the server moved).
LlmRoomProposerOptions llm_proposer_options(const MapSettings& settings, const std::optional<std::string>& base_url);

// The proposer of the settings over the map's labels and room embeddings; cache may be null (no
// caching). llm_url replaces the recorded server; http sets how it is asked (a refusal keeps the
// language model to its cached answers). Throws fmloc::Error for settings it cannot use.
std::unique_ptr<RoomProposer> make_room_proposer(const MapSettings& settings, const std::vector<MapLabel>& labels,
                                                 const std::vector<MapLabel>& room_labels, AnswerCache* cache,
                                                 const std::optional<std::string>& llm_url = std::nullopt,
                                                 const HttpOptions& http = {});
// The server a map's settings record for rooms (llm) or room embeddings, "" for none.
std::string recorded_llm_url(const MapSettings& settings);

}  // namespace fmloc
