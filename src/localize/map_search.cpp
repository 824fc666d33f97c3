#include "localize/map_search.hpp"

#include <algorithm>
#include <map>
#include <numeric>

namespace fmloc {
namespace {

// Frame indices by score, best first; equal scores in map order.
std::vector<int> by_score(std::span<const float> scores) {
  std::vector<int> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::ranges::stable_sort(order, std::greater{}, [&](int f) { return scores[static_cast<std::size_t>(f)]; });
  return order;
}

std::vector<float> percentiles(std::span<const float> scores) {
  const std::vector<int> order = by_score(scores);
  const float n = static_cast<float>(scores.size());
  std::vector<float> out(scores.size());
  for (std::size_t rank = 0; rank < order.size(); ++rank) {
    const std::size_t f = static_cast<std::size_t>(order[rank]);
    const bool tied = rank > 0 && scores[f] == scores[static_cast<std::size_t>(order[rank - 1])];
    out[f] = tied ? out[static_cast<std::size_t>(order[rank - 1])] : (n - static_cast<float>(rank)) / n;
  }
  return out;
}

}  // namespace

std::vector<ScoredFrame> rank_frames(std::span<const float> scores, int top) {
  std::vector<ScoredFrame> out;
  for (const int f : by_score(scores)) {
    if (static_cast<int>(out.size()) == top) break;
    out.push_back({f, scores[static_cast<std::size_t>(f)]});
  }
  return out;
}

std::vector<ScoredRoom> rank_rooms(std::span<const float> scores, std::span<const std::string> rooms, int best_k,
                                   int top) {
  std::map<std::string, ScoredRoom> by_room;
  for (const int f : by_score(scores)) {
    const std::string& room = rooms[static_cast<std::size_t>(f)];
    if (room.empty()) continue;
    ScoredRoom& r = by_room.try_emplace(room, ScoredRoom{room, 0, {}}).first->second;
    if (static_cast<int>(r.best.size()) < best_k) r.best.push_back({f, scores[static_cast<std::size_t>(f)]});
  }
  std::vector<ScoredRoom> out;
  for (auto& [name, room] : by_room) {
    double sum = 0;
    for (const ScoredFrame& f : room.best) sum += f.score;
    room.score = sum / static_cast<double>(room.best.size());
    out.push_back(std::move(room));
  }
  std::ranges::stable_sort(out, std::greater{}, &ScoredRoom::score);
  if (static_cast<int>(out.size()) > top) out.resize(static_cast<std::size_t>(top));
  return out;
}

std::vector<float> fused_ranks(std::span<const float> a, std::span<const float> b) {
  std::vector<float> out = percentiles(a);
  const std::vector<float> pb = percentiles(b);
  for (std::size_t f = 0; f < out.size(); ++f) out[f] = (out[f] + pb[f]) / 2;
  return out;
}

}  // namespace fmloc
