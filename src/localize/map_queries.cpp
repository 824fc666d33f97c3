#include "localize/map_queries.hpp"

#include <algorithm>
#include <chrono>

#include "map/map_builder.hpp"
#include "map/map_labels.hpp"
#include "map/room_proposers.hpp"

namespace fmloc {

MapQueries MapQueries::open(LoadedMap map, const std::optional<std::string>& model, const ClipOptions& options,
                            const std::optional<std::string>& llm_url, const std::optional<std::string>& embed_url) {
  MapQueries q{std::move(map), nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  if (uses_llm_proposer(q.map.settings) || !q.map.settings.room_embedding_options.empty()) {
    q.answer_store = std::make_unique<MapStore>(MapStore::open(q.map.file, MapStore::Mode::ReadWrite));
    q.answers = std::make_unique<MapAnswerCache>(*q.answer_store);
  }
  const MapSettings& s = q.map.settings;
  q.encoder = open_map_encoder(q.map.file, s, model, options);
  q.proposer = make_room_proposer(s, q.map.labels, q.map.room_labels, q.answers.get(), llm_url);
  q.describer = std::make_unique<Describer>(*q.encoder, *q.proposer, label_texts(q.map.labels),
                                            embedding_matrix(q.map.labels, s.embedding_dim),
                                            embeddings_by_text(q.map.room_labels),
                                            DescriberSettings{s.prompt_template, s.room_prompt_template, s.top_k});
  q.rooms = std::make_unique<RoomEmbedder>(s, q.describer->room_embeddings(), q.answers.get(), embed_url);
  return q;
}

Sequence MapQueries::read(const std::filesystem::path& dir, bool require_poses) const {
  return read_sequence(dir, {.require_poses = require_poses, .require_image_files = encoder->reads_image_files()});
}

std::vector<FrameDescription> MapQueries::describe(std::span<const Frame> frames,
                                                   const std::function<void(int, int, double)>& on_progress) {
  std::vector<FrameDescription> out;
  const int total = static_cast<int>(frames.size());
  const int batch = std::max(1, encoder->batch_size());
  const auto start = std::chrono::steady_clock::now();
  for (int first = 0; first < total; first += batch) {
    const int count = std::min(batch, total - first);
    for (FrameDescription& d : describer->describe(frames.subspan(first, count))) out.push_back(std::move(d));
    if (on_progress)
      on_progress(first + count, total, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return out;
}

std::vector<float> MapQueries::room_embedding(const FrameDescription& description) const {
  if (description.room.empty()) return {};
  return (*rooms)(description.room);
}

RoomEmbedding MapQueries::room_embedder() const {
  RoomEmbedder* embedder = rooms.get();  // stays where it is when the MapQueries moves
  return [embedder](const std::string& room) { return (*embedder)(room); };
}

}  // namespace fmloc
