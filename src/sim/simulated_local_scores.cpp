#include "sim/simulated_local_scores.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "fmloc/core.hpp"
#include "sim/sim_hash.hpp"

namespace fmloc {
namespace {

std::vector<Point2> texture_points(const SyntheticWorld& world, double spacing) {
  std::vector<Point2> points;
  for (const WallSegment& w : world.walls()) {
    const double length = std::hypot(w.b.x - w.a.x, w.b.y - w.a.y);
    const int n = std::max(1, static_cast<int>(length / spacing));
    for (int i = 0; i < n; ++i) {
      const double f = (i + 0.5) / n;
      points.push_back({w.a.x + f * (w.b.x - w.a.x), w.a.y + f * (w.b.y - w.a.y)});
    }
  }
  return points;
}

const SimFrame& frame_named(const std::vector<SimFrame>& run, const std::string& name, const char* what) {
  const auto it = std::ranges::find(run, name, &SimFrame::name);
  if (it == run.end())
    throw Error(fmt::format("simulated local features: '{}' is not a {} frame of the synthetic world", name, what));
  return *it;
}

double angle_between(double a, double b) { return std::abs(std::remainder(a - b, 2 * std::numbers::pi)); }

}  // namespace

SimulatedLocalScores::SimulatedLocalScores(const SyntheticWorld& world, std::span<const std::string> query_names,
                                           std::span<const std::string> reference_names, LocalSensorOptions options)
    : options_(options) {
  const std::vector<Point2> points = texture_points(world, options.texture_spacing_m);
  const auto sightings_of = [&](const std::vector<SimFrame>& run, std::span<const std::string> names, const char* what,
                                std::vector<std::vector<Sighting>>& out, std::vector<std::uint64_t>& keys) {
    for (const std::string& name : names) {
      const SimFrame& frame = frame_named(run, name, what);
      std::vector<Sighting> seen;
      const Point2 camera{frame.t[0], frame.t[1]};
      const double yaw = frame_yaw(frame);
      const std::uint64_t frame_key = splitmix64(options_.seed ^ fnv1a(frame.name));
      keys.push_back(frame_key);
      for (std::size_t p = 0; p < points.size(); ++p) {
        const double dx = points[p].x - camera.x, dy = points[p].y - camera.y;
        const double distance = std::hypot(dx, dy);
        if (distance > options_.max_range_m || distance == 0) continue;
        if (angle_between(std::atan2(dy, dx), yaw) > options_.fov_deg * std::numbers::pi / 360) continue;
        if (unit_uniform(frame_key ^ splitmix64(p)) >= options_.detection_rate) continue;
        if (!world.line_of_sight(camera, points[p])) continue;
        seen.push_back({static_cast<int>(p), std::atan2(-dy, -dx), distance});
      }
      out.push_back(std::move(seen));
    }
  };
  sightings_of(world.query_run(), query_names, "query", queries_, query_keys_);
  sightings_of(world.reference_run(), reference_names, "reference", references_, reference_keys_);
}

double SimulatedLocalScores::score(int query, int reference) const {
  const std::vector<Sighting>& a = queries_.at(query);
  const std::vector<Sighting>& b = references_.at(reference);
  const double max_angle = options_.max_view_angle_deg * std::numbers::pi / 180;
  int matched = 0;
  for (std::size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i].point < b[j].point) {
      ++i;
    } else if (b[j].point < a[i].point) {
      ++j;
    } else {
      const double ratio = std::max(a[i].distance, b[j].distance) / std::min(a[i].distance, b[j].distance);
      matched += angle_between(a[i].bearing, b[j].bearing) <= max_angle && ratio <= options_.max_scale_ratio;
      ++i, ++j;
    }
  }
  const std::uint64_t pair_key = splitmix64(query_keys_[query] ^ splitmix64(reference_keys_[reference]));
  return matched + static_cast<int>(unit_uniform(pair_key) * (options_.chance_inliers + 1));
}

}  // namespace fmloc
