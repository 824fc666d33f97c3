#include "filter/transitions.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

#include "fmloc/core.hpp"
#include "io/median.hpp"
#include "io/parallel.hpp"

namespace fmloc {
namespace {

// Balancing stops when every row of D W D sums to 1 within this, or after kMaxBalancingRounds.
constexpr double kBalanceTolerance = 1e-12;
constexpr int kMaxBalancingRounds = 10'000;

using Cell = std::tuple<std::int64_t, std::int64_t, std::int64_t>;

// The positions bucketed into cubes of side `size`: the points within `size` of a point lie in
// the 27 cubes around its own. A hash table finds a cube's points, which lie together (in point
// order) with their positions beside them.
class Grid {
 public:
  Grid(std::span<const std::array<double, 3>> points, double size) : points_(points), size_(size) {
    std::vector<std::pair<Cell, int>> entries;
    entries.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) entries.push_back({cell_of(points[i]), static_cast<int>(i)});
    std::ranges::sort(entries);
    cells_.reserve(entries.size());
    for (std::size_t k = 0; k < entries.size(); ++k) {
      if (k == 0 || entries[k].first != entries[k - 1].first) cells_.emplace(entries[k].first, Range{k, k});
      ++cells_.at(entries[k].first).end;
      point_.push_back(entries[k].second);
      position_.push_back(points[entries[k].second]);
    }
  }

  // Calls visit(j, squared distance) for every point j != i within `size` of point i, cube by
  // cube (x, then y, then z), in point order within a cube.
  template <typename Visit>
  void near(int i, const Visit& visit) const {
    const auto [x, y, z] = cell_of(points_[i]);
    const double limit = size_ * size_;
    const auto& p = points_[i];
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto cell = cells_.find(Cell{x + dx, y + dy, z + dz});
          if (cell == cells_.end()) continue;
          for (std::size_t k = cell->second.begin; k < cell->second.end; ++k) {
            if (point_[k] == i) continue;
            const auto& q = position_[k];
            const double d2 = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
            if (d2 <= limit) visit(point_[k], d2);
          }
        }
  }

 private:
  struct Range {
    std::size_t begin, end;
  };
  struct CellHash {
    std::size_t operator()(const Cell& c) const {
      const auto [x, y, z] = c;
      return std::hash<std::uint64_t>{}((std::uint64_t(x) * 0x9E3779B97F4A7C15ull) ^ (std::uint64_t(y) * 0xC2B2AE3D27D4EB4Full) ^
                                        (std::uint64_t(z) * 0x165667B19E3779F9ull));
    }
  };
  Cell cell_of(const std::array<double, 3>& p) const {
    return {static_cast<std::int64_t>(std::floor(p[0] / size_)), static_cast<std::int64_t>(std::floor(p[1] / size_)),
            static_cast<std::int64_t>(std::floor(p[2] / size_))};
  }

  std::span<const std::array<double, 3>> points_;
  double size_;
  std::unordered_map<Cell, Range, CellHash> cells_;
  std::vector<int> point_;                        // by cube, then point
  std::vector<std::array<double, 3>> position_;  // point_'s
};

// Which rooms may follow one another: the same room, rooms linked by nearby references, or a
// reference without a room.
class RoomGraph {
 public:
  RoomGraph(std::span<const ReferencePlace> places, std::span<const std::array<double, 3>> positions) {
    std::map<std::string, int> ids;
    for (const ReferencePlace& p : places) {
      int id = -1;
      if (p.room) id = ids.try_emplace(*p.room, static_cast<int>(ids.size())).first->second;
      room_.push_back(id);
    }
    names_.resize(ids.size());
    for (const auto& [name, id] : ids) names_[id] = name;
    if (positions.empty() || ids.size() < 2) return;
    const Grid grid(positions, kRoomLinkDistance);
    for (int i = 0; i < static_cast<int>(places.size()); ++i)
      grid.near(i, [&](int j, double) {
        if (room_[i] >= 0 && room_[j] >= 0 && room_[i] < room_[j]) linked_.insert(key(room_[i], room_[j]));
      });
  }

  bool joins(int i, int j) const {
    const int a = room_[i], b = room_[j];
    return a < 0 || b < 0 || a == b || linked_.contains(key(std::min(a, b), std::max(a, b)));
  }

  std::vector<std::pair<std::string, std::string>> links() const {
    std::vector<std::pair<std::string, std::string>> out;
    for (const std::uint64_t k : linked_) {
      const std::string &a = names_[k >> 32], &b = names_[k & 0xffffffffu];
      out.emplace_back(std::min(a, b), std::max(a, b));
    }
    std::ranges::sort(out);
    return out;
  }

 private:
  static std::uint64_t key(int a, int b) { return std::uint64_t(a) << 32 | std::uint32_t(b); }

  std::vector<int> room_;  // per place, -1 for none
  std::vector<std::string> names_;
  std::unordered_set<std::uint64_t> linked_;  // key(a, b), a < b
};

void add_symmetric(std::vector<std::vector<Transition>>& rows, int i, int j, double weight) {
  rows[i].push_back({j, weight});
  rows[j].push_back({i, weight});
}

// Sorts a row by state and keeps a state listed twice (a pair found from both ends, with the same
// weight: d² is symmetric) once; returns the row's new end.
template <typename Iterator>
Iterator tidy(Iterator first, Iterator last) {
  std::sort(first, last, [](const Transition& a, const Transition& b) { return a.state < b.state; });
  return std::unique(first, last, [](const Transition& a, const Transition& b) { return a.state == b.state; });
}

void check_motion(double motion_m) {
  if (!(motion_m > 0 && std::isfinite(motion_m)))
    throw Error(fmt::format("the motion scale must be a positive number of metres per frame, not {}", motion_m));
}

// The rows' loops run in blocks of this many rows on OpenMP's threads: each row's arithmetic is
// the same whichever thread does it, so the graph is too.
constexpr int kBlockRows = 1 << 14;
template <typename Task>
void for_row_blocks(int n, const Task& task) {
  parallel_for((n + kBlockRows - 1) / kBlockRows, [&](int b) { task(b, b * kBlockRows, std::min(n, (b + 1) * kBlockRows)); });
}

}  // namespace

TransitionGraph::TransitionGraph(const std::vector<std::vector<Transition>>& rows,
                                 std::vector<std::pair<std::string, std::string>> links)
    : room_links_(std::move(links)) {
  row_begin_.push_back(0);
  for (const std::vector<Transition>& row : rows) {
    std::vector<Transition> tidied = row;
    tidied.erase(tidy(tidied.begin(), tidied.end()), tidied.end());
    transitions_.insert(transitions_.end(), tidied.begin(), tidied.end());
    row_begin_.push_back(transitions_.size());
  }
  balance();
}

TransitionGraph::TransitionGraph(std::vector<std::size_t> row_begin, std::vector<Transition> transitions,
                                 std::vector<std::pair<std::string, std::string>> links)
    : row_begin_(std::move(row_begin)), transitions_(std::move(transitions)), room_links_(std::move(links)) {
  balance();
}

void TransitionGraph::balance() {
  // Symmetric Sinkhorn-Knopp (Knight 2008): d <- sqrt(d / (W d)) until d_i (W d)_i = 1 for all i.
  const int n = size();
  std::vector<double> d(n, 1.0), wd(n), worst((n + kBlockRows - 1) / kBlockRows);
  for (int round = 0; round < kMaxBalancingRounds; ++round) {
    for_row_blocks(n, [&](int block, int first, int last) {
      worst[block] = 0;
      for (int i = first; i < last; ++i) {
        double sum = 0;
        for (const Transition& t : from(i)) sum += t.probability * d[t.state];
        wd[i] = sum;
        worst[block] = std::max(worst[block], std::abs(d[i] * sum - 1));
      }
    });
    if (*std::ranges::max_element(worst) <= kBalanceTolerance) break;
    for (int i = 0; i < n; ++i) d[i] = std::sqrt(d[i] / wd[i]);
  }
  for_row_blocks(n, [&](int, int first, int last) {
    for (int i = first; i < last; ++i)
      for (std::size_t k = row_begin_[i]; k < row_begin_[i + 1]; ++k)
        transitions_[k].probability = d[i] * transitions_[k].probability * d[transitions_[k].state];
  });
}

TransitionGraph TransitionGraph::of_places(std::span<const ReferencePlace> places, double motion_m) {
  check_motion(motion_m);
  if (places.empty()) throw Error("no reference frames to move between");
  const int n = static_cast<int>(places.size());
  const double two_variance = 2 * motion_m * motion_m;

  const bool posed = std::ranges::all_of(places, [](const ReferencePlace& p) { return p.position.has_value(); });
  if (!posed) {
    // Along the map's order: |i - j| references, as far as the radius and the neighbour count allow.
    std::vector<std::vector<Transition>> rows(n);
    for (int i = 0; i < n; ++i) rows[i].push_back({i, 1.0});
    const int reach = std::clamp(static_cast<int>(kTransitionRadius * motion_m), 1, kTransitionNeighbours / 2);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j <= std::min(n - 1, i + reach); ++j) add_symmetric(rows, i, j, std::exp(-double(j - i) * (j - i) / two_variance));
    return TransitionGraph(rows, {});
  }

  std::vector<std::array<double, 3>> positions;
  positions.reserve(n);
  for (const ReferencePlace& p : places) positions.push_back(*p.position);
  const RoomGraph rooms(places, positions);
  const Grid grid(positions, kTransitionRadius * motion_m);
  // Each reference's kTransitionNeighbours nearest that its room joins, with their weights:
  // chosen[i * K + k] for k < count[i].
  constexpr int K = kTransitionNeighbours;
  std::vector<Transition> chosen(std::size_t(n) * K);
  std::vector<int> count(n, 0);
  for_row_blocks(n, [&](int, int first, int last) {
    std::vector<std::pair<double, int>> near;
    for (int i = first; i < last; ++i) {
      near.clear();
      grid.near(i, [&](int j, double d2) {
        if (rooms.joins(i, j)) near.emplace_back(d2, j);
      });
      // The K nearest, by distance and then state: the pairs differ, so they are one set.
      const auto end = near.begin() + std::min<std::size_t>(near.size(), K);
      std::nth_element(near.begin(), end, near.end());
      for (auto it = near.begin(); it != end; ++it) chosen[std::size_t(i) * K + count[i]++] = {it->second, std::exp(-it->first / two_variance)};
    }
  });
  // The symmetric rows: a reference itself, those it chose and those that chose it.
  std::vector<std::size_t> begin(n + 1, 0);
  for (int i = 0; i < n; ++i) {
    begin[i + 1] += 1 + count[i];
    for (int k = 0; k < count[i]; ++k) ++begin[chosen[std::size_t(i) * K + k].state + 1];
  }
  for (int i = 0; i < n; ++i) begin[i + 1] += begin[i];
  std::vector<Transition> all(begin[n]);
  std::vector<std::size_t> next(begin.begin(), begin.end() - 1);
  for (int i = 0; i < n; ++i) all[next[i]++] = {i, 1.0};
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < count[i]; ++k) {
      const Transition& c = chosen[std::size_t(i) * K + k];
      all[next[i]++] = c;
      all[next[c.state]++] = {i, c.probability};
    }
  chosen = {};
  std::vector<std::size_t> end(n);
  for_row_blocks(n, [&](int, int first, int last) {
    for (int i = first; i < last; ++i) end[i] = tidy(all.begin() + begin[i], all.begin() + begin[i + 1]) - all.begin();
  });
  // Rows moved down over the duplicates they dropped.
  std::vector<std::size_t> row_begin{0};
  for (int i = 0; i < n; ++i) {
    std::copy(all.begin() + begin[i], all.begin() + end[i], all.begin() + row_begin.back());
    row_begin.push_back(row_begin.back() + end[i] - begin[i]);
  }
  all.resize(row_begin.back());
  all.shrink_to_fit();
  return TransitionGraph(std::move(row_begin), std::move(all), rooms.links());
}

double TransitionGraph::typical_motion(std::span<const ReferencePlace> places) {
  if (places.empty()) throw Error("no reference frames to move between");
  if (!std::ranges::all_of(places, [](const ReferencePlace& p) { return p.position.has_value(); })) return 1;
  std::vector<double> steps;
  for (std::size_t i = 1; i < places.size(); ++i) {
    const std::array<double, 3>& a = *places[i - 1].position;
    const std::array<double, 3>& b = *places[i].position;
    const double d = std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    if (d > 0) steps.push_back(d);  // a frame taken twice at one place is no step
  }
  return steps.empty() ? 1 : median(std::move(steps));
}

TransitionGraph TransitionGraph::of_weights(int states, std::span<const Weight> weights) {
  if (states < 1) throw Error("no states to move between");
  std::vector<std::vector<Transition>> rows(states);
  for (const Weight& w : weights) {
    if (w.from < 0 || w.to < 0 || w.from >= states || w.to >= states || !(w.weight > 0))
      throw Error(fmt::format("transition weight ({}, {}, {}) out of range", w.from, w.to, w.weight));
    rows[w.from].push_back({w.to, w.weight});
    if (w.to != w.from) rows[w.to].push_back({w.from, w.weight});
  }
  for (int i = 0; i < states; ++i)
    if (std::ranges::find(rows[i], i, &Transition::state) == rows[i].end()) rows[i].push_back({i, 1.0});
  return TransitionGraph(rows, {});
}

TransitionGraph TransitionGraph::joined(std::span<const TransitionGraph> parts, std::span<const Link> links) {
  std::vector<std::vector<Transition>> rows;
  std::vector<std::pair<std::string, std::string>> room_links;
  for (const TransitionGraph& part : parts) {
    const int offset = static_cast<int>(rows.size());
    for (int i = 0; i < part.size(); ++i) {
      std::vector<Transition>& row = rows.emplace_back();
      for (const Transition& t : part.from(i)) row.push_back({offset + t.state, t.probability});
    }
    room_links.insert(room_links.end(), part.room_links().begin(), part.room_links().end());
  }
  const int n = static_cast<int>(rows.size());
  if (n == 0) throw Error("no states to move between");
  // A link weighs what the stronger of its two ends gives its likeliest other state: as if the two
  // were neighbours.
  const auto strongest = [&](int i) {
    double best = 0;
    for (const Transition& t : rows[i])
      if (t.state != i) best = std::max(best, t.probability);
    return best > 0 ? best : rows[i].front().probability;  // a state alone: its own
  };
  std::vector<std::pair<int, Transition>> added;
  for (const Link& link : links) {
    if (link.a < 0 || link.b < 0 || link.a >= n || link.b >= n)
      throw Error(fmt::format("transition link ({}, {}) out of range", link.a, link.b));
    if (link.a == link.b) continue;
    const double weight = std::max(strongest(link.a), strongest(link.b));
    added.push_back({link.a, {link.b, weight}});
    added.push_back({link.b, {link.a, weight}});
  }
  for (auto& [from, t] : added) rows[from].push_back(t);
  std::ranges::sort(room_links);
  room_links.erase(std::unique(room_links.begin(), room_links.end()), room_links.end());
  return TransitionGraph(std::move(rows), std::move(room_links));
}

}  // namespace fmloc
