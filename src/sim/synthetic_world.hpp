#pragma once
// A simulated office floor, so that FM-Loc's scoring, matching and evaluation can be tested,
// benchmarked and demonstrated without pretrained weights: four rooms, landmarks, repeated and
// movable objects, and a reference and a query run through them.
//
// Conventions: the floor plan lies in the world x-y plane (metres), z points up. The camera is at
// height 1.2 m and looks along its pose's local +x axis, which stays horizontal; its orientation is
// a yaw about world z (0: looking along world +x), so q = (0, 0, sin(yaw / 2), cos(yaw / 2)) as
// (x, y, z, w), camera to world.
//
// office_floor() pins the layout (see the table in synthetic_world.cpp):
//   rooms       kitchen [0,8]x[0,7], conference room [8,20]x[0,7], hallway [0,20]x[7,10],
//               office [6,16]x[10,16]; the hallway joins each room through a 1.6 m door opening.
//   objects     93: 26 static unique ones, 5 to 9 per room (the landmarks projector screen,
//               whiteboard, fire extinguisher, living wall portrait, exit sign and dishwasher machine
//               among them, and a mirror, printer, bookshelf, coffee machine...); 57 repeated ones
//               (chairs, windows, doors, clocks, potted plants, tvs, trash cans, radiators, pinboards
//               in several rooms; desks, monitors, keyboards, mice in the office);
//               10 movable cups, laptops, bottles, plates, a bowl and a backpack, each in another room
//               or at least 2 m away in the query run. Labels are COCO's or fmloc's indoor labels'
//               (data/indoor_labels.txt) where one fits.
//   labels      109: the 45 object labels, then 64 labels of fmloc's default list that name nothing
//               on the floor, so that the sensor scores a list as long as a real CLIP user's.
//   reference   200 poses evenly spaced (about 0.53 m) along a tour of all four rooms, heading along
//               the tour with a uniform jitter of up to 5 degrees.
//   query       100 poses along the same tour, each 0.5-1.5 m from the nearest reference pose (a
//               random walk across the tour, never through a wall, at least 0.3 m from any wall), with
//               the heading of that reference pose plus a uniform offset of up to 30 degrees.
// The seed drives the jitter of both runs; the floor plan and the objects are fixed.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace fmloc {

struct Point2 {
  double x = 0, y = 0;
};

enum class ObjectKind {
  StaticUnique,  // one instance on the floor that never moves: a landmark
  Repeated,      // static, with several instances, usually in several rooms (chairs, windows)
  Movable,       // somewhere else in the query run (cups, laptops, bottles, plates)
};

struct WorldObject {
  std::string label;
  ObjectKind kind;
  std::array<double, 3> position;        // x, y and the height of its centre in the reference run (m)
  std::array<double, 3> query_position;  // the same in the query run: differs only for movable objects
  double size;                           // its physical extent (m), what its apparent size comes from

  const std::array<double, 3>& position_in(bool query_run) const { return query_run ? query_position : position; }
};

struct Room {
  std::string name;
  double x0, y0, x1, y1;  // the rectangle [x0, x1) x [y0, y1)

  bool contains(double x, double y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
};

// A piece of the room boundaries with the door openings cut out; walls block the view.
struct WallSegment {
  Point2 a, b;
};

// One camera pose of a run, named like the image it stands for.
struct SimFrame {
  std::string name;         // "ref_0000.png", ..., "query_0000.png", ...
  std::array<double, 3> t;  // camera position: x, y, camera height
  std::array<double, 4> q;  // x, y, z, w: the yaw about world z
  std::string room;         // the room the camera is in
};

std::array<double, 4> yaw_quaternion(double yaw);
double frame_yaw(const SimFrame& frame);  // the inverse of yaw_quaternion, in (-pi, pi]

class SyntheticWorld {
 public:
  static constexpr double camera_height = 1.2;

  static SyntheticWorld office_floor(std::uint64_t seed = 7);

  const std::vector<Room>& rooms() const { return rooms_; }
  const std::vector<WorldObject>& objects() const { return objects_; }
  const std::vector<WallSegment>& walls() const { return walls_; }
  // The labels a sensor scores: every object label once, in the order of objects(), then the
  // labels of fmloc's default list (COCO's and the indoor ones) of things that are nowhere on the
  // floor, but for near-synonyms of objects on it and ceiling light.
  const std::vector<std::string>& labels() const { return labels_; }
  // The name of the room containing (x, y), or "" outside every room.
  std::string room_at(double x, double y) const;
  // Whether the straight line between the two points crosses no wall (touching an end does not count).
  bool line_of_sight(Point2 from, Point2 to) const;

  const std::vector<SimFrame>& reference_run() const { return reference_; }
  const std::vector<SimFrame>& query_run() const { return query_; }

 private:
  std::vector<Room> rooms_;
  std::vector<WorldObject> objects_;
  std::vector<WallSegment> walls_;
  std::vector<std::string> labels_;
  std::vector<SimFrame> reference_, query_;
};

}  // namespace fmloc
