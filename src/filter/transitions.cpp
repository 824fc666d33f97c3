#include "filter/transitions.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <tuple>
#include <unordered_set>

#include "fmloc/core.hpp"
#include "io/median.hpp"

namespace fmloc {
namespace {

// Balancing stops when every row of D W D sums to 1 within this, or after kMaxBalancingRounds.
constexpr double kBalanceTolerance = 1e-12;
constexpr int kMaxBalancingRounds = 10'000;

using Cell = std::tuple<std::int64_t, std::int64_t, std::int64_t>;

// The positions bucketed into cubes of side `size`: the points within `size` of a point lie in
// the 27 cubes around its own.
class Grid {
 public:
  Grid(std::span<const std::array<double, 3>> points, double size) : points_(points), size_(size) {
    entries_.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) entries_.push_back({cell_of(points[i]), static_cast<int>(i)});
    std::ranges::sort(entries_);
  }

  // Calls visit(j, squared distance) for every point j != i within `size` of point i.
  template <typename Visit>
  void near(int i, const Visit& visit) const {
    const auto [x, y, z] = cell_of(points_[i]);
    const double limit = size_ * size_;
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const Cell cell{x + dx, y + dy, z + dz};
          for (auto it = std::ranges::lower_bound(entries_, Entry{cell, -1}); it != entries_.end() && it->cell == cell; ++it) {
            if (it->point == i) continue;
            const auto& p = points_[i];
            const auto& q = points_[it->point];
            const double d2 = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
            if (d2 <= limit) visit(it->point, d2);
          }
        }
  }

 private:
  struct Entry {
    Cell cell;
    int point;
    auto operator<=>(const Entry&) const = default;
  };
  Cell cell_of(const std::array<double, 3>& p) const {
    return {static_cast<std::int64_t>(std::floor(p[0] / size_)), static_cast<std::int64_t>(std::floor(p[1] / size_)),
            static_cast<std::int64_t>(std::floor(p[2] / size_))};
  }

  std::span<const std::array<double, 3>> points_;
  double size_;
  std::vector<Entry> entries_;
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

// Each row sorted by state, a pair listed twice (found from both ends) kept once.
void tidy(std::vector<std::vector<Transition>>& rows) {
  for (std::vector<Transition>& row : rows) {
    std::ranges::sort(row, {}, &Transition::state);
    row.erase(std::unique(row.begin(), row.end(), [](const Transition& a, const Transition& b) { return a.state == b.state; }),
              row.end());
  }
}

void check_motion(double motion_m) {
  if (!(motion_m > 0 && std::isfinite(motion_m)))
    throw Error(fmt::format("the motion scale must be a positive number of metres per frame, not {}", motion_m));
}

}  // namespace

TransitionGraph::TransitionGraph(std::vector<std::vector<Transition>> rows,
                                 std::vector<std::pair<std::string, std::string>> links)
    : room_links_(std::move(links)) {
  // Symmetric Sinkhorn-Knopp (Knight 2008): d <- sqrt(d / (W d)) until d_i (W d)_i = 1 for all i.
  const int n = static_cast<int>(rows.size());
  std::vector<double> d(n, 1.0), wd(n);
  for (int round = 0; round < kMaxBalancingRounds; ++round) {
    double worst = 0;
    for (int i = 0; i < n; ++i) {
      double sum = 0;
      for (const Transition& t : rows[i]) sum += t.probability * d[t.state];
      wd[i] = sum;
      worst = std::max(worst, std::abs(d[i] * sum - 1));
    }
    if (worst <= kBalanceTolerance) break;
    for (int i = 0; i < n; ++i) d[i] = std::sqrt(d[i] / wd[i]);
  }
  row_begin_.reserve(n + 1);
  row_begin_.push_back(0);
  for (int i = 0; i < n; ++i) {
    for (const Transition& t : rows[i]) transitions_.push_back({t.state, d[i] * t.probability * d[t.state]});
    row_begin_.push_back(transitions_.size());
  }
}

TransitionGraph TransitionGraph::of_places(std::span<const ReferencePlace> places, double motion_m) {
  check_motion(motion_m);
  if (places.empty()) throw Error("no reference frames to move between");
  const int n = static_cast<int>(places.size());
  const double two_variance = 2 * motion_m * motion_m;
  std::vector<std::vector<Transition>> rows(n);
  for (int i = 0; i < n; ++i) rows[i].push_back({i, 1.0});

  const bool posed = std::ranges::all_of(places, [](const ReferencePlace& p) { return p.position.has_value(); });
  if (!posed) {
    // Along the map's order: |i - j| references, as far as the radius and the neighbour count allow.
    const int reach = std::clamp(static_cast<int>(kTransitionRadius * motion_m), 1, kTransitionNeighbours / 2);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j <= std::min(n - 1, i + reach); ++j) add_symmetric(rows, i, j, std::exp(-double(j - i) * (j - i) / two_variance));
    tidy(rows);
    return TransitionGraph(std::move(rows), {});
  }

  std::vector<std::array<double, 3>> positions;
  for (const ReferencePlace& p : places) positions.push_back(*p.position);
  const RoomGraph rooms(places, positions);
  const Grid grid(positions, kTransitionRadius * motion_m);
  std::vector<std::pair<double, int>> near;
  for (int i = 0; i < n; ++i) {
    near.clear();
    grid.near(i, [&](int j, double d2) {
      if (rooms.joins(i, j)) near.emplace_back(d2, j);
    });
    const auto end = near.begin() + std::min<std::size_t>(near.size(), kTransitionNeighbours);
    std::partial_sort(near.begin(), end, near.end());
    for (auto it = near.begin(); it != end; ++it) add_symmetric(rows, i, it->second, std::exp(-it->first / two_variance));
  }
  tidy(rows);
  return TransitionGraph(std::move(rows), rooms.links());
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
  tidy(rows);
  return TransitionGraph(std::move(rows), {});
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
  tidy(rows);
  std::ranges::sort(room_links);
  room_links.erase(std::unique(room_links.begin(), room_links.end()), room_links.end());
  return TransitionGraph(std::move(rows), std::move(room_links));
}

}  // namespace fmloc
