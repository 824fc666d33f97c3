#include "map/room_embeddings.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "fmloc/error.hpp"

namespace fmloc {

void set_embedding_server(MapSettings& settings, const std::string& url, const std::string& model) {
  settings.room_embedding_options = nlohmann::json{{"url", url}, {"model", model}}.dump();
  settings.room_embedding_source = fmt::format("openai-compatible embeddings {} model {}", url, model);
}

RoomEmbedder::RoomEmbedder(const MapSettings& settings, const std::map<std::string, std::vector<float>>& clip_rooms,
                           AnswerCache* cache, const std::optional<std::string>& url)
    : clip_rooms_(clip_rooms) {
  if (settings.room_embedding_options.empty()) return;
  try {
    const nlohmann::json options = nlohmann::json::parse(settings.room_embedding_options);
    model_ = options.at("model").get<std::string>();
    server_ = std::make_unique<OpenAiClient>(url.value_or(options.at("url").get<std::string>()), HttpOptions{}, cache);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("the map's embedding-server options are unreadable: {}", e.what()));
  }
}

std::vector<float> RoomEmbedder::operator()(const std::string& room) {
  const std::lock_guard lock(mutex_);
  if (!server_) {
    const auto it = clip_rooms_.find(room);
    if (it == clip_rooms_.end()) throw Error(fmt::format("room label \"{}\" has no embedding", room));
    return it->second;
  }
  auto it = fetched_.find(room);
  if (it == fetched_.end()) it = fetched_.emplace(room, server_->embeddings(model_, std::vector{room}).at(0)).first;
  return it->second;
}

}  // namespace fmloc
