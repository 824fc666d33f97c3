#include "sim/synthetic_world.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numbers>
#include <random>
#include <utility>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

constexpr double degrees = std::numbers::pi / 180;
constexpr int reference_frames = 200;
constexpr int query_frames = 100;
constexpr double reference_heading_jitter = 5 * degrees;
constexpr double query_heading_offset = 30 * degrees;
constexpr double query_min_offset = 0.5, query_max_offset = 1.5;  // to the nearest reference pose (m)
constexpr double query_walk_step = 0.25;                            // how far the offset moves per pose (m)
constexpr double wall_clearance = 0.3;                              // no query pose is nearer a wall (m)
constexpr double door_width = 1.6;
constexpr int query_attempts = 1000;

// Uniform in [lo, hi), from the generator's bits alone: std::uniform_real_distribution's algorithm
// differs between standard libraries, and a seed should give the same runs with each of them.
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

double distance(Point2 a, Point2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

double distance_to_segment(Point2 p, const WallSegment& w) {
  const double dx = w.b.x - w.a.x, dy = w.b.y - w.a.y;
  const double t = std::clamp(((p.x - w.a.x) * dx + (p.y - w.a.y) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
  return distance(p, {w.a.x + t * dx, w.a.y + t * dy});
}

// > 0 when c lies left of the line from a to b.
double orientation(Point2 a, Point2 b, Point2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

bool segments_cross(Point2 p, Point2 q, const WallSegment& w) {
  return orientation(p, q, w.a) * orientation(p, q, w.b) < 0 && orientation(w.a, w.b, p) * orientation(w.a, w.b, q) < 0;
}

double wrap_angle(double a) { return std::remainder(a, 2 * std::numbers::pi); }

// A polyline walked at constant speed: positions and headings by arc length.
class Path {
 public:
  explicit Path(std::vector<Point2> waypoints) : points_(std::move(waypoints)), start_{0} {
    for (std::size_t i = 1; i < points_.size(); ++i) start_.push_back(start_.back() + distance(points_[i - 1], points_[i]));
  }
  double length() const { return start_.back(); }
  Point2 at(double s) const {
    const std::size_t i = leg(s);
    const double f = (std::clamp(s, 0.0, length()) - start_[i]) / (start_[i + 1] - start_[i]);
    return {points_[i].x + f * (points_[i + 1].x - points_[i].x), points_[i].y + f * (points_[i + 1].y - points_[i].y)};
  }
  double heading_at(double s) const {
    const std::size_t i = leg(s);
    return std::atan2(points_[i + 1].y - points_[i].y, points_[i + 1].x - points_[i].x);
  }

 private:
  std::size_t leg(double s) const {
    const auto it = std::upper_bound(start_.begin(), start_.end() - 1, s);
    return static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(it - start_.begin() - 1, 0, std::ssize(start_) - 2));
  }
  std::vector<Point2> points_;
  std::vector<double> start_;  // arc length at each waypoint
};

// Appends the axis-aligned wall from lo to hi along x (horizontal) or y, at `fixed` on the other
// axis, leaving out the door openings centred on it.
void add_wall(std::vector<WallSegment>& walls, bool horizontal, double fixed, double lo, double hi,
              const std::vector<Point2>& doors) {
  const auto point = [&](double along) { return horizontal ? Point2{along, fixed} : Point2{fixed, along}; };
  std::vector<double> centres;
  for (const Point2& d : doors) {
    const double along = horizontal ? d.x : d.y, across = horizontal ? d.y : d.x;
    if (across == fixed && along > lo && along < hi) centres.push_back(along);
  }
  std::sort(centres.begin(), centres.end());
  double start = lo;
  for (const double c : centres) {
    walls.push_back({point(start), point(c - door_width / 2)});
    start = c + door_width / 2;
  }
  walls.push_back({point(start), point(hi)});
}

WorldObject fixed_object(std::string label, ObjectKind kind, double x, double y, double z, double size) {
  return {std::move(label), kind, {x, y, z}, {x, y, z}, size};
}

WorldObject movable_object(std::string label, std::array<double, 3> reference, std::array<double, 3> query, double size) {
  return {std::move(label), ObjectKind::Movable, reference, query, size};
}

// The openings between the hallway and the kitchen, the conference room and the office; each holds
// an open door, seen from both sides.
const std::vector<Point2> door_openings = {{4, 7}, {14, 7}, {11, 10}};

std::vector<WorldObject> office_objects() {
  using enum ObjectKind;
  // Wall-mounted objects sit 5 cm inside their room, so that a line of sight ending at them never
  // grazes the wall.
  std::vector<WorldObject> objects = {
      // kitchen
      fixed_object("dishwasher machine", StaticUnique, 1.2, 0.35, 0.45, 0.6),
      fixed_object("sink", StaticUnique, 2.6, 0.3, 0.9, 0.6),
      fixed_object("microwave", StaticUnique, 4.2, 0.3, 1.1, 0.5),
      fixed_object("toaster", StaticUnique, 5.2, 0.3, 1.0, 0.3),
      fixed_object("oven", StaticUnique, 7.7, 5.0, 0.45, 0.6),
      fixed_object("refrigerator", StaticUnique, 0.4, 5.8, 0.9, 1.8),
      fixed_object("dining table", StaticUnique, 5.0, 4.0, 0.4, 1.5),
      fixed_object("vase", StaticUnique, 5.0, 4.0, 0.9, 0.3),
      fixed_object("coffee machine", StaticUnique, 7.7, 2.8, 1.0, 0.4),
      fixed_object("chair", Repeated, 4.2, 4.0, 0.5, 0.9),
      fixed_object("chair", Repeated, 5.8, 4.0, 0.5, 0.9),
      fixed_object("chair", Repeated, 5.0, 3.2, 0.5, 0.9),
      fixed_object("chair", Repeated, 5.0, 4.8, 0.5, 0.9),
      fixed_object("window", Repeated, 6.5, 0.05, 1.5, 1.2),
      fixed_object("window", Repeated, 0.05, 2.2, 1.5, 1.2),
      fixed_object("clock", Repeated, 2.0, 6.95, 2.0, 0.35),
      fixed_object("tv", Repeated, 6.0, 6.95, 1.8, 1.0),
      fixed_object("potted plant", Repeated, 7.4, 1.0, 0.5, 0.8),
      fixed_object("trash can", Repeated, 7.6, 6.6, 0.35, 0.5),
      fixed_object("radiator", Repeated, 6.5, 0.1, 0.4, 1.0),
      fixed_object("radiator", Repeated, 0.1, 2.2, 0.4, 1.0),
      movable_object("cup", {5.0, 4.3, 0.8}, {13.0, 3.6, 0.8}, 0.12),
      movable_object("bottle", {3.6, 0.4, 0.95}, {12.3, 14.1, 0.8}, 0.3),
      movable_object("plate", {4.7, 3.8, 0.8}, {2.0, 0.4, 0.95}, 0.25),
      movable_object("plate", {5.3, 4.2, 0.8}, {14.5, 3.2, 0.8}, 0.25),
      movable_object("bowl", {3.2, 0.4, 0.95}, {12.3, 13.8, 0.8}, 0.2),
      // conference room
      fixed_object("projector screen", StaticUnique, 19.95, 3.5, 1.6, 2.0),
      fixed_object("conference room table", StaticUnique, 14.0, 3.5, 0.4, 4.0),
      fixed_object("pinboard", Repeated, 8.05, 2.0, 1.5, 1.2),
      fixed_object("flipchart", StaticUnique, 18.8, 6.3, 1.2, 1.0),
      fixed_object("filing cabinet", StaticUnique, 19.6, 1.0, 0.5, 0.8),
      fixed_object("lamp", StaticUnique, 8.5, 6.5, 0.9, 0.5),
      fixed_object("chair", Repeated, 12.0, 2.6, 0.5, 0.9),
      fixed_object("chair", Repeated, 14.0, 2.6, 0.5, 0.9),
      fixed_object("chair", Repeated, 16.0, 2.6, 0.5, 0.9),
      fixed_object("chair", Repeated, 12.0, 4.4, 0.5, 0.9),
      fixed_object("chair", Repeated, 14.0, 4.4, 0.5, 0.9),
      fixed_object("chair", Repeated, 16.0, 4.4, 0.5, 0.9),
      fixed_object("window", Repeated, 11.0, 0.05, 1.5, 1.2),
      fixed_object("window", Repeated, 14.5, 0.05, 1.5, 1.2),
      fixed_object("window", Repeated, 18.2, 0.05, 1.5, 1.2),
      fixed_object("clock", Repeated, 19.95, 5.8, 2.1, 0.35),
      fixed_object("potted plant", Repeated, 9.6, 6.5, 0.5, 0.8),
      fixed_object("trash can", Repeated, 8.4, 0.4, 0.35, 0.5),
      fixed_object("radiator", Repeated, 11.0, 0.1, 0.4, 1.0),
      fixed_object("radiator", Repeated, 14.5, 0.1, 0.4, 1.0),
      fixed_object("radiator", Repeated, 18.2, 0.1, 0.4, 1.0),
      movable_object("laptop", {12.0, 3.4, 0.8}, {12.6, 13.9, 0.8}, 0.4),
      movable_object("bottle", {15.0, 3.6, 0.8}, {10.5, 3.6, 0.8}, 0.3),
      // hallway
      fixed_object("fire extinguisher", StaticUnique, 7.0, 9.95, 0.6, 0.5),
      fixed_object("living wall portrait", StaticUnique, 11.0, 7.05, 1.5, 2.0),
      fixed_object("exit sign", StaticUnique, 19.95, 8.5, 2.2, 0.4),
      fixed_object("bench", StaticUnique, 17.0, 7.3, 0.45, 1.5),
      fixed_object("mirror", StaticUnique, 2.0, 7.05, 1.5, 1.0),
      fixed_object("printer", StaticUnique, 9.0, 9.6, 0.5, 0.6),
      fixed_object("poster", StaticUnique, 15.8, 7.05, 1.5, 0.9),
      fixed_object("door", Repeated, 2.0, 9.95, 1.0, 2.0),  // closed, to rooms off the map
      fixed_object("door", Repeated, 17.5, 9.95, 1.0, 2.0),
      fixed_object("trash can", Repeated, 19.6, 7.4, 0.35, 0.5),
      fixed_object("window", Repeated, 0.05, 8.5, 1.5, 1.2),
      fixed_object("clock", Repeated, 4.0, 9.95, 2.1, 0.35),
      fixed_object("pinboard", Repeated, 14.3, 9.95, 1.5, 1.2),
      fixed_object("potted plant", Repeated, 0.6, 9.4, 0.5, 0.8),
      fixed_object("potted plant", Repeated, 19.4, 9.5, 0.5, 0.8),
      // office
      fixed_object("whiteboard", StaticUnique, 15.95, 12.3, 1.4, 1.8),
      fixed_object("couch", StaticUnique, 7.6, 10.6, 0.4, 1.8),
      fixed_object("book", StaticUnique, 6.3, 15.0, 1.2, 0.8),
      fixed_object("bookshelf", StaticUnique, 6.3, 11.8, 1.0, 1.6),
      fixed_object("water dispenser", StaticUnique, 15.6, 14.8, 0.6, 0.5),
      fixed_object("tv", Repeated, 6.05, 13.0, 1.5, 1.0),
      fixed_object("desk", Repeated, 8.5, 14.0, 0.4, 1.4),
      fixed_object("desk", Repeated, 12.5, 14.0, 0.4, 1.4),
      fixed_object("computer monitor", Repeated, 8.5, 14.3, 1.0, 0.55),
      fixed_object("computer monitor", Repeated, 12.5, 14.3, 1.0, 0.55),
      fixed_object("keyboard", Repeated, 8.5, 13.9, 0.78, 0.45),
      fixed_object("keyboard", Repeated, 12.5, 13.9, 0.78, 0.45),
      fixed_object("chair", Repeated, 8.5, 13.2, 0.5, 0.9),
      fixed_object("chair", Repeated, 12.5, 13.2, 0.5, 0.9),
      fixed_object("window", Repeated, 8.0, 15.95, 1.5, 1.2),
      fixed_object("window", Repeated, 13.5, 15.95, 1.5, 1.2),
      fixed_object("clock", Repeated, 14.7, 15.95, 2.2, 0.35),
      fixed_object("potted plant", Repeated, 15.4, 10.6, 0.5, 0.8),
      fixed_object("trash can", Repeated, 15.6, 15.6, 0.35, 0.5),
      fixed_object("radiator", Repeated, 8.0, 15.9, 0.4, 1.0),
      fixed_object("radiator", Repeated, 13.5, 15.9, 0.4, 1.0),
      fixed_object("mouse", Repeated, 8.9, 13.9, 0.76, 0.1),
      fixed_object("mouse", Repeated, 12.9, 13.9, 0.76, 0.1),
      movable_object("cup", {8.7, 13.9, 0.8}, {3.0, 0.4, 0.95}, 0.12),
      movable_object("laptop", {8.3, 13.9, 0.8}, {16.0, 3.4, 0.8}, 0.4),
      movable_object("backpack", {14.8, 12.5, 0.3}, {18.5, 3.0, 0.3}, 0.5),
  };
  for (const Point2& d : door_openings) objects.push_back(fixed_object("door", Repeated, d.x, d.y, 1.0, 2.0));
  return objects;
}

// The labels of fmloc's default list (data/coco_labels.txt, data/indoor_labels.txt) that name
// nothing on the floor, as a real CLIP label list holds them: the scores a sensor gives them are
// noise. Left out: near-synonyms of objects on the floor (office chair, notice board, shelf) and
// ceiling light, which every real room has but this world does not model.
const std::vector<std::string> distractor_labels = {
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bird", "cat", "dog", "horse", "sheep", "cow", "elephant", "bear",
    "zebra", "giraffe", "umbrella", "handbag", "tie", "suitcase", "frisbee", "skis", "snowboard", "sports ball", "kite",
    "baseball bat", "baseball glove", "skateboard", "surfboard", "tennis racket", "wine glass", "fork", "knife",
    "spoon", "banana", "apple", "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "bed",
    "toilet", "remote", "cell phone", "scissors", "teddy bear", "hair drier", "toothbrush", "kitchen cabinet", "kettle",
    "curtain", "staircase", "elevator door"};

// The reference tour: hallway, a loop through the kitchen, the conference room, the office, and
// back along the hallway to the exit.
const std::vector<Point2> reference_tour = {
    {1.5, 8.5},  {4, 8.5},    {4, 5.5},    {6.5, 5.5},  {6.5, 2},   {1.5, 2},    {1.5, 5.5},
    {4, 5.5},    {4, 8.5},    {14, 8.5},   {14, 5.6},   {18.5, 5.6}, {18.5, 1.5}, {9.5, 1.5},
    {9.5, 5.6},  {14, 5.6},   {14, 8.5},   {11, 8.5},   {11, 11.5}, {14.5, 11.5}, {14.5, 15},
    {7, 15},     {7, 11.5},   {11, 11.5},  {11, 8.5},   {19, 8.5}};

std::string frame_name(const char* prefix, int index) { return fmt::format("{}_{:04d}.png", prefix, index); }

}  // namespace

std::array<double, 4> yaw_quaternion(double yaw) { return {0, 0, std::sin(yaw / 2), std::cos(yaw / 2)}; }

double frame_yaw(const SimFrame& frame) { return wrap_angle(2 * std::atan2(frame.q[2], frame.q[3])); }

SyntheticWorld SyntheticWorld::office_floor(std::uint64_t seed) {
  SyntheticWorld world;
  world.rooms_ = {{"kitchen", 0, 0, 8, 7},
                  {"conference room", 8, 0, 20, 7},
                  {"hallway", 0, 7, 20, 10},
                  {"office", 6, 10, 16, 16}};
  world.objects_ = office_objects();
  for (const Room& r : world.rooms_) {
    add_wall(world.walls_, true, r.y0, r.x0, r.x1, door_openings);
    add_wall(world.walls_, true, r.y1, r.x0, r.x1, door_openings);
    add_wall(world.walls_, false, r.x0, r.y0, r.y1, door_openings);
    add_wall(world.walls_, false, r.x1, r.y0, r.y1, door_openings);
  }
  for (const WorldObject& o : world.objects_)
    if (std::find(world.labels_.begin(), world.labels_.end(), o.label) == world.labels_.end()) world.labels_.push_back(o.label);
  world.labels_.insert(world.labels_.end(), distractor_labels.begin(), distractor_labels.end());

  std::mt19937_64 rng(seed);
  const Path tour(reference_tour);
  const auto make_frame = [&](std::string name, Point2 p, double yaw) {
    return SimFrame{std::move(name), {p.x, p.y, camera_height}, yaw_quaternion(yaw), world.room_at(p.x, p.y)};
  };
  for (int i = 0; i < reference_frames; ++i) {
    const double s = (i + 0.5) * tour.length() / reference_frames;
    const double yaw = tour.heading_at(s) + uniform(rng, -reference_heading_jitter, reference_heading_jitter);
    world.reference_.push_back(make_frame(frame_name("ref", i), tour.at(s), yaw));
  }

  const auto nearest_reference = [&](Point2 p) -> const SimFrame& {
    const auto by_distance = [&](const SimFrame& a, const SimFrame& b) {
      return distance(p, {a.t[0], a.t[1]}) < distance(p, {b.t[0], b.t[1]});
    };
    return *std::min_element(world.reference_.begin(), world.reference_.end(), by_distance);
  };
  const auto clear_of_walls = [&](Point2 p) {
    return std::all_of(world.walls_.begin(), world.walls_.end(),
                       [&](const WallSegment& w) { return distance_to_segment(p, w) >= wall_clearance; });
  };
  // The offset across the tour walks smoothly from pose to pose; where it would end in a wall or
  // too near or far from the reference poses, it is drawn afresh on either side.
  const double spacing = tour.length() / query_frames;
  double offset = (query_min_offset + query_max_offset) / 2;
  for (int i = 0; i < query_frames; ++i) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == query_attempts)
        throw Error(fmt::format("synthetic world: no free query position near the tour at {:.1f} m", i * spacing));
      double s = (i + 0.5) * spacing;
      if (attempt == 0) {
        offset = std::clamp(offset + uniform(rng, -query_walk_step, query_walk_step), -query_max_offset, query_max_offset);
      } else {
        s += uniform(rng, -spacing / 2, spacing / 2);
        offset = uniform(rng, query_min_offset, query_max_offset) * (uniform(rng, 0, 1) < 0.5 ? -1 : 1);
      }
      const Point2 on_tour = tour.at(s);
      const double across = tour.heading_at(s) + std::numbers::pi / 2;
      const Point2 p{on_tour.x + offset * std::cos(across), on_tour.y + offset * std::sin(across)};
      const SimFrame& nearest = nearest_reference(p);
      const double d = distance(p, {nearest.t[0], nearest.t[1]});
      if (d < query_min_offset || d > query_max_offset || world.room_at(p.x, p.y).empty() || !clear_of_walls(p) ||
          !world.line_of_sight(on_tour, p))
        continue;
      const double yaw = frame_yaw(nearest) + uniform(rng, -query_heading_offset, query_heading_offset);
      world.query_.push_back(make_frame(frame_name("query", i), p, yaw));
      break;
    }
  }
  return world;
}

std::string SyntheticWorld::room_at(double x, double y) const {
  for (const Room& r : rooms_)
    if (r.contains(x, y)) return r.name;
  return "";
}

bool SyntheticWorld::line_of_sight(Point2 from, Point2 to) const {
  return std::none_of(walls_.begin(), walls_.end(), [&](const WallSegment& w) { return segments_cross(from, to, w); });
}

}  // namespace fmloc
