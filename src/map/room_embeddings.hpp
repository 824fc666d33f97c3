#pragma once
// e(room) of the paper's eq. 4: by default CLIP's text embedding of the room prompt (the one the
// room was grounded with), or, as the paper does with GPT-3's, an embedding server's
// (POST /v1/embeddings), whose answers are cached in the map like the language model's.
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "llm/openai_client.hpp"
#include "map/map_store.hpp"

namespace fmloc {

// Records an embedding server as the settings' room-embedding source.
void set_embedding_server(MapSettings& settings, const std::string& url, const std::string& model);

class RoomEmbedder {
 public:
  // clip_rooms: CLIP's unit embeddings by room label (a describer's, which grow with new rooms);
  // used unless the settings name an embedding server (url replaces its recorded URL; http sets
  // how it is asked, a refusal keeping it to the cached embeddings).
  RoomEmbedder(const MapSettings& settings, const std::map<std::string, std::vector<float>>& clip_rooms,
               AnswerCache* cache, const std::optional<std::string>& url = std::nullopt, const HttpOptions& http = {});

  // The embedding server the settings record, "" for CLIP's text encoder.
  static std::string recorded_url(const MapSettings& settings);

  // The unit embedding of a room label. Safe to call from several threads.
  std::vector<float> operator()(const std::string& room);

 private:
  const std::map<std::string, std::vector<float>>& clip_rooms_;
  std::unique_ptr<OpenAiClient> server_;
  std::string model_;
  std::mutex mutex_;
  std::map<std::string, std::vector<float>> fetched_;
};

}  // namespace fmloc
