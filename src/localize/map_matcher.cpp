#include "localize/map_matcher.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "descriptor/embedding_math.hpp"
#include "localize/global_index.hpp"
#include "fmloc/core.hpp"

namespace fmloc {
namespace {

// The rooms of the references, each with its e(room).
RoomTable room_table(const LoadedMap& map, const RoomEmbedding& room_embedding) {
  RoomTable rooms;
  for (const StoredFrame& frame : map.frames) {
    const std::string& room = frame.description->room;
    if (!room.empty() && std::ranges::find(rooms.labels, room) == rooms.labels.end())
      rooms.add(room, room_embedding(room));
  }
  return rooms;
}

int room_index(const RoomTable& rooms, const std::string& room) {
  if (room.empty()) return -1;
  const auto it = std::ranges::find(rooms.labels, room);
  if (it == rooms.labels.end()) throw Error(fmt::format("room label \"{}\" has no embedding in the map", room));
  return static_cast<int>(it - rooms.labels.begin());
}

std::vector<Descriptor> reference_descriptors(const LoadedMap& map, const MatchOptions& options,
                                              const RoomTable& rooms, int& emptied) {
  std::vector<Descriptor> out;
  out.reserve(map.frames.size());
  for (const StoredFrame& frame : map.frames) {
    FilteredObjects filtered = filtered_objects(*frame.description, map.settings.logit_scale_exp, options);
    emptied += filtered.emptied;
    out.push_back({std::move(filtered.matched), room_index(rooms, frame.description->room)});
  }
  return out;
}

// The query's room as the one entry of a table (normalised as the references' are).
RoomTable query_room_table(const FrameDescription& query, std::span<const float> room_embedding) {
  RoomTable table;
  if (!query.room.empty()) table.add(query.room, {room_embedding.begin(), room_embedding.end()});
  return table;
}

}  // namespace

LoadedMap LoadedMap::load(const std::filesystem::path& file) {
  const MapStore store = MapStore::open(file, MapStore::Mode::ReadOnly);
  const std::optional<MapSettings> settings = store.settings();
  if (!settings) throw Error(fmt::format("{}: the map was never built (run fmloc map build)", file.string()));
  LoadedMap map{file, *settings, store.labels(), store.frames(), store.room_labels(), {}};
  if (!settings->room_proposer_options.empty() || !settings->room_embedding_options.empty())
    map.answers = store.cached_answers();
  const auto undescribed = std::ranges::count_if(map.frames, [](const StoredFrame& f) { return !f.description; });
  if (undescribed > 0)
    throw Error(fmt::format("{}: {} of {} frames are not described yet; run the same fmloc map build again to finish it",
                            file.string(), undescribed, map.frames.size()));
  if (map.frames.empty()) throw Error(fmt::format("{}: the map has no frames", file.string()));
  return map;
}

FilteredObjects filtered_objects(const FrameDescription& description, float logit_scale_exp, const MatchOptions& options) {
  std::vector<ObjectScore> top = top_k(label_scores(description.cosines, logit_scale_exp), options.top_k);
  if (!options.landmarks) return {top, top, false};
  std::vector<ObjectScore> kept = landmark_objects(description.cosines, top, *options.landmarks, options.landmark_rule,
                                                   logit_scale_exp, options.top_k);
  if (!kept.empty()) return {kept, kept, false};
  return {{}, options.landmark_empty == LandmarkEmpty::Fallback ? std::move(top) : std::vector<ObjectScore>{}, true};
}

Descriptor descriptor_of(const FrameDescription& description, float logit_scale_exp, const MatchOptions& options,
                         int room) {
  return {filtered_objects(description, logit_scale_exp, options).matched, room};
}

MapMatcher::MapMatcher(const LoadedMap& map, MatchOptions options, const RoomEmbedding& room_embedding,
                       GlobalSearch global)
    : options_(std::move(options)),
      logit_scale_exp_(map.settings.logit_scale_exp),
      rooms_(room_table(map, room_embedding)),
      references_(reference_descriptors(map, options_, rooms_, emptied_references_)),
      index_(references_, rooms_, options_.theta),
      unit_embeddings_(unit_image_embeddings(map)),
      global_(std::move(global)) {}

std::vector<std::pair<int, double>> MapMatcher::global_top(const FrameDescription& query, int n) const {
  const std::vector<float> q = unit_vector(query.image_embedding);
  std::vector<std::pair<int, double>> scored;
  if (global_.index) {
    std::vector<std::int64_t> candidates;
    global_.index->probe(q.data(), 1, global_.nprobe, std::span(&candidates, 1));
    scored.reserve(candidates.size());
    for (const std::int64_t r : candidates) scored.emplace_back(static_cast<int>(r), dot(q, unit_embeddings_[r]));
  } else {
    scored.reserve(unit_embeddings_.size());
    for (std::size_t r = 0; r < unit_embeddings_.size(); ++r) scored.emplace_back(static_cast<int>(r), dot(q, unit_embeddings_[r]));
  }
  const auto better = [](const auto& a, const auto& b) { return a.second != b.second ? a.second > b.second : a.first < b.first; };
  const auto end = scored.begin() + std::min<std::size_t>(std::max(n, 0), scored.size());
  std::partial_sort(scored.begin(), end, scored.end(), better);
  scored.erase(end, scored.end());
  return scored;
}

Descriptor MapMatcher::query_descriptor(const FrameDescription& query) const {
  return descriptor_of(query, logit_scale_exp_, options_, query.room.empty() ? -1 : 0);
}

FilteredObjects MapMatcher::query_objects(const FrameDescription& query) const {
  return filtered_objects(query, logit_scale_exp_, options_);
}

bool MapMatcher::refuses(const FrameDescription& query) const {
  return options_.landmark_empty == LandmarkEmpty::Unknown && query_objects(query).emptied;
}

std::vector<Match> MapMatcher::localize(const FrameDescription& query, std::span<const float> room_embedding) const {
  return index_.top_n(query_descriptor(query), query_room_table(query, room_embedding), options_.top_n,
                      options_.min_score);
}

std::vector<Match> MapMatcher::top(const FrameDescription& query, std::span<const float> room_embedding, int n) const {
  return index_.top_n(query_descriptor(query), query_room_table(query, room_embedding), n);
}

MapMatcher::PreparedQuery MapMatcher::prepare(const FrameDescription& query, std::span<const float> room_embedding) const {
  const RoomTable room = query_room_table(query, room_embedding);
  return {query_descriptor(query), room.size() ? room.embeddings[0] : std::vector<float>{}};
}

Similarity MapMatcher::similarity(const PreparedQuery& query, int reference) const {
  const Descriptor& r = references_.at(reference);
  const double object = object_similarity(query.descriptor.objects, r.objects);
  const double room =
      query.room.empty() || r.room < 0 ? 0.0 : room_similarity(query.room, rooms_.embeddings[r.room], options_.theta);
  return {object + room, object, room};
}

std::vector<int> landmark_ids(const std::vector<std::string>& landmarks, const std::vector<MapLabel>& labels,
                              const std::string& source) {
  std::vector<int> ids;
  for (const std::string& landmark : landmarks) {
    const auto it = std::ranges::find(labels, landmark, &MapLabel::text);
    if (it == labels.end()) throw Error(fmt::format("{}: landmark \"{}\" is not a label of the map", source, landmark));
    ids.push_back(static_cast<int>(it - labels.begin()));
  }
  std::ranges::sort(ids);
  return ids;
}

}  // namespace fmloc
