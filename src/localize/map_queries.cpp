#include "localize/map_queries.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "fmloc/core.hpp"
#include "map/map_labels.hpp"
#include "map/room_proposers.hpp"

namespace fmloc {

MapQueries::MapQueries(std::shared_ptr<const LoadedMap> map, std::unique_ptr<SceneEncoder> encoder,
                       std::unique_ptr<AnswerCache> cache, const MapServers& servers)
    : map_(std::move(map)), encoder_(std::move(encoder)), cache_(std::move(cache)), answers_(map_->answers, *cache_) {
  const MapSettings& s = map_->settings;
  // A server the map names is asked only when the caller names it too: the map may come from
  // anyone, and the API key and the query's labels go where a request goes. Until then the stored
  // answers serve, and a missing one fails naming the server, before anything is sent.
  const auto http = [&](const std::optional<std::string>& given, const std::string& recorded, const char* what,
                        const char* option) {
    HttpOptions options;
    options.deadline_s = servers.deadline_s;
    if (!given)
      options.refusal = fmt::format(
          "{}: the map's {} come from the server at {}, and an answer this run needs is not cached; nothing was "
          "sent: pass that URL as LocalizerOptions::{} to ask it",
          map_->file.string(), what, recorded, option);
    return options;
  };
  proposer_ = make_room_proposer(s, map_->labels, map_->room_labels, &answers_, servers.llm_url,
                                 http(servers.llm_url, recorded_llm_url(s), "rooms", "llm_url"));
  describer_ = std::make_unique<Describer>(*encoder_, *proposer_, label_texts(map_->labels),
                                           embedding_matrix(map_->labels, s.embedding_dim),
                                           embeddings_by_text(map_->room_labels),
                                           DescriberSettings{s.prompt_template, s.room_prompt_template, s.top_k});
  rooms_ = std::make_unique<RoomEmbedder>(
      s, describer_->room_embeddings(), &answers_, servers.embedding_url,
      http(servers.embedding_url, RoomEmbedder::recorded_url(s), "room embeddings", "embedding_url"));
}

std::vector<FrameDescription> MapQueries::describe(std::span<const ImageInput> frames,
                                                   const std::function<bool(int, int, double)>& on_progress) {
  std::vector<FrameDescription> out;
  const int total = static_cast<int>(frames.size());
  const int batch = std::max(1, encoder_->batch_size());
  const auto start = std::chrono::steady_clock::now();
  for (int first = 0; first < total; first += batch) {
    const int count = std::min(batch, total - first);
    {
      const std::lock_guard lock(mutex_);
      for (FrameDescription& d : describer_->describe(frames.subspan(first, count))) out.push_back(std::move(d));
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (on_progress && !on_progress(first + count, total, seconds) && first + count < total)
      throw Cancelled(fmt::format("stopped after describing {} of {} frames", first + count, total));
  }
  return out;
}

std::vector<float> MapQueries::room_embedding(const FrameDescription& description) {
  if (description.room.empty()) return {};
  const std::lock_guard lock(mutex_);
  return (*rooms_)(description.room);
}

RoomEmbedding MapQueries::room_embedder() {
  return [this](const std::string& room) {
    const std::lock_guard lock(mutex_);
    return (*rooms_)(room);
  };
}

Matrix MapQueries::encode_texts(std::span<const std::string> texts, std::string_view prompt_template) {
  const std::lock_guard lock(mutex_);
  return encoder_->encode_labels(texts, prompt_template);
}

}  // namespace fmloc
