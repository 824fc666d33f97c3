// fmloc.hpp: searching a map in words, frames and rooms ranked by the CLIP cosine of a text.
#include <fmt/format.h>

#include <algorithm>

#include "api/internal.hpp"
#include "descriptor/descriptor.hpp"
#include "descriptor/label_list.hpp"
#include "io/json.hpp"
#include "io/names.hpp"
#include "localize/map_search.hpp"

namespace fmloc {

std::string_view search_by_name(SearchBy by) {
  switch (by) {
    case SearchBy::Frame: return "frame";
    case SearchBy::Room: return "room";
  }
  return "?";
}

SearchBy parse_search_by(std::string_view name) {
  return parse_name(name, {SearchBy::Frame, SearchBy::Room}, search_by_name, "search ranking");
}

std::string_view search_label_scores_name(SearchLabelScores scores) {
  switch (scores) {
    case SearchLabelScores::Cosine: return "cosine";
    case SearchLabelScores::Fused: return "fused";
  }
  return "?";
}

SearchLabelScores parse_search_label_scores(std::string_view name) {
  return parse_name(name, {SearchLabelScores::Cosine, SearchLabelScores::Fused}, search_label_scores_name,
                    "search label scores");
}

namespace {

// The room each frame shows: the one fmloc found in it, not the ground truth of where the camera
// stood. A camera in the hallway looking through the kitchen door sees the sink in the kitchen
// (docs/guide.md has the measurement), and every map has found rooms.
std::vector<std::string> frame_rooms(const LoadedMap& map) {
  std::vector<std::string> rooms;
  for (const StoredFrame& f : map.frames) rooms.push_back(f.description->room);
  return rooms;
}

// Every frame's stored label score s(l) of label `label` (the softmax over the map's label list).
std::vector<float> stored_label_scores(const LoadedMap& map, std::size_t label) {
  std::vector<float> out;
  for (const StoredFrame& f : map.frames)
    out.push_back(label_scores(f.description->cosines, map.settings.logit_scale_exp)[label]);
  return out;
}

FrameHit frame_hit(const LoadedMap& map, const std::vector<std::string>& rooms, const ScoredFrame& f) {
  const MapFrame& frame = map.frames[static_cast<std::size_t>(f.frame)].frame;
  return {frame.name, frame.pose, rooms[static_cast<std::size_t>(f.frame)], f.score};
}

RoomHit room_hit(const LoadedMap& map, const std::vector<std::string>& rooms, const ScoredRoom& r) {
  RoomHit hit{r.room, r.score, {}, std::nullopt};
  for (const ScoredFrame& f : r.best) hit.frames.push_back(frame_hit(map, rooms, f));
  std::array<double, 3> sum{};
  int posed = 0;
  for (std::size_t f = 0; f < map.frames.size(); ++f)
    if (const auto& pose = map.frames[f].frame.pose; pose && rooms[f] == r.room) {
      for (int i = 0; i < 3; ++i) sum[i] += pose->t[i];
      ++posed;
    }
  if (posed > 0) hit.centroid = std::array{sum[0] / posed, sum[1] / posed, sum[2] / posed};
  return hit;
}

nlohmann::json frame_json(const FrameHit& f) {
  nlohmann::json pose = nullptr;
  if (f.pose) pose = {{"t", f.pose->t}, {"q", f.pose->q}};
  return {{"name", f.name}, {"pose", pose}, {"room", f.room}, {"score", f.score}};
}

}  // namespace

std::vector<SearchResult> Localizer::search(std::span<const std::string> texts, const SearchOptions& options) const {
  options.check();
  const Impl& l = *impl_;
  const LoadedMap& map = l.queries->map();
  const std::string prompt = options.prompt.value_or(map.settings.prompt_template);
  const Matrix scores = cosines(l.map.embeddings(), l.queries->encode_texts(texts, prompt));  // [frames, texts]
  const std::vector<std::string> rooms = frame_rooms(map);
  std::vector<SearchResult> out;
  for (std::size_t t = 0; t < texts.size(); ++t) {
    std::vector<float> column;
    for (int f = 0; f < scores.rows; ++f) column.push_back(scores.row(f)[t]);
    const auto label = std::ranges::find(l.labels, texts[t]);
    if (options.label_scores == SearchLabelScores::Fused && label != l.labels.end())
      column = fused_ranks(column, stored_label_scores(map, static_cast<std::size_t>(label - l.labels.begin())));
    SearchResult& result = out.emplace_back(SearchResult{texts[t], options.by, {}, {}});
    if (options.by == SearchBy::Frame)
      for (const ScoredFrame& f : rank_frames(column, options.top)) result.frames.push_back(frame_hit(map, rooms, f));
    else
      for (const ScoredRoom& r : rank_rooms(column, rooms, options.room_frames, options.top))
        result.rooms.push_back(room_hit(map, rooms, r));
  }
  return out;
}

std::vector<SearchResult> Map::search(std::span<const std::string> texts, const SearchOptions& options) const {
  options.check();  // before the model loads
  return Localizer(*this).search(texts, options);
}

std::string search_json(std::span<const SearchResult> results) {
  nlohmann::json out = nlohmann::json::array();
  for (const SearchResult& r : results) {
    nlohmann::json ranking = nlohmann::json::array();
    for (const FrameHit& f : r.frames) ranking.push_back(frame_json(f));
    for (const RoomHit& room : r.rooms) {
      nlohmann::json frames = nlohmann::json::array();
      for (const FrameHit& f : room.frames) frames.push_back(frame_json(f));
      ranking.push_back({{"room", room.room},
                         {"score", room.score},
                         {"frames", frames},
                         {"centroid", room.centroid ? nlohmann::json(*room.centroid) : nlohmann::json(nullptr)}});
    }
    out.push_back({{"text", r.text}, {"by", search_by_name(r.by)}, {r.by == SearchBy::Frame ? "frames" : "rooms", ranking}});
  }
  return out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";  // a text need not be UTF-8
}

}  // namespace fmloc
