#include "map/room_embeddings.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "fmloc/core.hpp"
#include "io/json.hpp"

namespace fmloc {

void set_embedding_server(MapSettings& settings, const std::string& url, const std::string& model) {
  settings.room_embedding_options = nlohmann::json{{"url", url}, {"model", model}}.dump();
  settings.room_embedding_source = fmt::format("openai-compatible embeddings {} model {}", url, model);
}

namespace {

// The map's embedding server: its url and model.
std::pair<std::string, std::string> recorded_server(const MapSettings& settings) {
  try {
    const nlohmann::json options = parse_json(settings.room_embedding_options, "the map's embedding-server options");
    return {options.at("url").get<std::string>(), options.at("model").get<std::string>()};
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("the map's embedding-server options are unreadable: {}", e.what()));
  }
}

}  // namespace

RoomEmbedder::RoomEmbedder(const MapSettings& settings, const std::map<std::string, std::vector<float>>& clip_rooms,
                           AnswerCache* cache, const std::optional<std::string>& url, const HttpOptions& http)
    : clip_rooms_(clip_rooms) {
  if (settings.room_embedding_options.empty()) return;
  const auto [recorded, model] = recorded_server(settings);
  model_ = model;
  server_ = std::make_unique<OpenAiClient>(url.value_or(recorded), http, cache);
}

std::string RoomEmbedder::recorded_url(const MapSettings& settings) {
  return settings.room_embedding_options.empty() ? "" : recorded_server(settings).first;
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
