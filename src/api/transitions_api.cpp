// internal.hpp: the sequence filter's transitions, computed once and kept in the map's derived data.
#include <fmt/format.h>

#include "api/internal.hpp"

namespace fmloc {

std::vector<ReferencePlace> reference_places(std::span<const StoredFrame> frames) {
  std::vector<ReferencePlace> places;
  places.reserve(frames.size());
  for (const StoredFrame& f : frames)
    places.push_back({f.frame.pose ? std::optional(f.frame.pose->t) : std::nullopt, f.frame.true_room});
  return places;
}

std::string transitions_key(double motion_m) { return fmt::format("transitions motion={}", motion_m); }

void store_transitions(MapStore& store, std::span<const StoredFrame> frames) {
  // The motion scale a trajectory of default options filters with: a number (auto is not stored).
  const std::optional<double> motion_m = TrajectoryOptions{}.filter_motion_m;
  if (!motion_m || store.has_derived(transitions_key(*motion_m))) return;
  std::vector<StoredFrame> read;
  if (frames.empty()) frames = read = store.frames();
  const std::vector<ReferencePlace> places = reference_places(frames);
  if (!places.empty()) store.put_derived(transitions_key(*motion_m), TransitionGraph::of_places(places, *motion_m).bytes());
}

std::optional<TransitionGraph> stored_transitions(const MapStore& store, double motion_m, std::size_t references) {
  const std::string key = transitions_key(motion_m);
  const std::optional<std::vector<std::byte>> bytes = store.derived(key);
  if (!bytes) return std::nullopt;
  TransitionGraph graph = TransitionGraph::of_bytes(*bytes, fmt::format("{}: derived '{}'", store.file().string(), key));
  if (static_cast<std::size_t>(graph.size()) != references) return std::nullopt;
  return graph;
}

}  // namespace fmloc
