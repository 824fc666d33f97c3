#include "map/room_proposers.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "fmloc/core.hpp"
#include "io/json.hpp"
#include "map/map_labels.hpp"

namespace fmloc {
namespace {

std::unique_ptr<RoomProposer> vocabulary_proposer(const MapSettings& settings, const std::vector<MapLabel>& labels,
                                                  const std::vector<MapLabel>& room_labels) {
  const std::map<std::string, std::vector<float>> rooms = embeddings_by_text(room_labels);
  std::vector<MapLabel> vocabulary;
  for (const std::string& room : settings.room_vocabulary) {
    const auto it = rooms.find(room);
    if (it == rooms.end()) throw Error(fmt::format("room vocabulary label \"{}\" has no embedding in the map", room));
    vocabulary.push_back({room, it->second});
  }
  return std::make_unique<VocabularyRoomProposer>(settings.room_vocabulary,
                                                  embedding_matrix(vocabulary, settings.embedding_dim),
                                                  embedding_matrix(labels, settings.embedding_dim),
                                                  settings.room_candidates, "the map's room vocabulary");
}

// A language-model proposer that owns its fallback.
class LlmWithFallback : public RoomProposer {
 public:
  LlmWithFallback(const LlmRoomProposerOptions& options, AnswerCache* cache, std::unique_ptr<RoomProposer> fallback)
      : fallback_(std::move(fallback)), llm_(options, cache, fallback_.get()) {}
  std::string identity() const override { return llm_.identity(); }
  std::vector<std::vector<std::string>> propose(std::span<const RoomRequest> requests) override {
    return llm_.propose(requests);
  }

 private:
  std::unique_ptr<RoomProposer> fallback_;
  LlmRoomProposer llm_;
};

}  // namespace

void set_llm_proposer(MapSettings& settings, const LlmRoomProposerOptions& options) {
  settings.room_proposer_options = nlohmann::json{{"url", options.base_url},
                                                  {"model", options.model},
                                                  {"api", llm_api_name(options.api)},
                                                  {"samples", options.samples},
                                                  {"temperature", options.temperature},
                                                  {"max_tokens", options.max_tokens},
                                                  {"stop", options.stop},
                                                  {"seed", options.seed}}
                                       .dump();
  settings.room_proposer =
      LlmRoomProposer(options).identity() + "; fallback: " +
      vocabulary_proposer_identity(settings.room_vocabulary.size(), settings.room_candidates);
}

bool uses_llm_proposer(const MapSettings& settings) { return !settings.room_proposer_options.empty(); }

LlmRoomProposerOptions llm_proposer_options(const MapSettings& settings, const std::optional<std::string>& base_url) {
  try {
    const nlohmann::json j = parse_json(settings.room_proposer_options, "the map's language-model options");
    LlmRoomProposerOptions o;
    o.base_url = base_url.value_or(j.at("url").get<std::string>());
    o.model = j.at("model").get<std::string>();
    o.api = parse_llm_api(j.at("api").get<std::string>());
    o.samples = j.at("samples").get<int>();
    o.temperature = j.at("temperature").get<double>();
    o.max_tokens = j.at("max_tokens").get<int>();
    o.stop = j.at("stop").get<std::vector<std::string>>();
    o.seed = j.at("seed").get<std::int64_t>();
    return o;
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("the map's language-model options are unreadable: {}", e.what()));
  }
}

std::unique_ptr<RoomProposer> make_room_proposer(const MapSettings& settings, const std::vector<MapLabel>& labels,
                                                 const std::vector<MapLabel>& room_labels, AnswerCache* cache,
                                                 const std::optional<std::string>& llm_url, const HttpOptions& http) {
  std::unique_ptr<RoomProposer> vocabulary = vocabulary_proposer(settings, labels, room_labels);
  if (!uses_llm_proposer(settings)) return vocabulary;
  LlmRoomProposerOptions options = llm_proposer_options(settings, llm_url);
  options.http = http;
  return std::make_unique<LlmWithFallback>(options, cache, std::move(vocabulary));
}

std::string recorded_llm_url(const MapSettings& settings) {
  return uses_llm_proposer(settings) ? llm_proposer_options(settings, std::nullopt).base_url : "";
}

}  // namespace fmloc
