#include "sim/synthetic_world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <set>

#include "fmloc/core.hpp"
#include "sim/vision_language_sensor.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

constexpr double degrees = std::numbers::pi / 180;

double distance(const SimFrame& a, const SimFrame& b) { return std::hypot(a.t[0] - b.t[0], a.t[1] - b.t[1]); }

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1]);
}

const SimFrame& nearest(const SimFrame& frame, const std::vector<SimFrame>& run) {
  return *std::min_element(run.begin(), run.end(),
                           [&](const SimFrame& a, const SimFrame& b) { return distance(frame, a) < distance(frame, b); });
}

SimFrame camera(double x, double y, double yaw_deg, std::string name = "probe.png") {
  return {std::move(name), {x, y, SyntheticWorld::camera_height}, yaw_quaternion(yaw_deg * degrees), ""};
}

std::size_t index_of(const std::vector<std::string>& labels, const std::string& label) {
  const auto it = std::find(labels.begin(), labels.end(), label);
  EXPECT_NE(it, labels.end()) << label;
  return static_cast<std::size_t>(it - labels.begin());
}

std::vector<std::string> data_labels(const char* file) {
  std::ifstream in(test::repo_data_dir() / file);
  std::vector<std::string> labels;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') labels.push_back(line);
  return labels;
}

bool same_frames(const std::vector<SimFrame>& a, const std::vector<SimFrame>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const SimFrame& x, const SimFrame& y) {
    return x.name == y.name && x.t == y.t && x.q == y.q && x.room == y.room;
  });
}

double wall_distance(const SimFrame& f, const WallSegment& w) {
  const double dx = w.b.x - w.a.x, dy = w.b.y - w.a.y;
  const double t = std::clamp(((f.t[0] - w.a.x) * dx + (f.t[1] - w.a.y) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
  return std::hypot(f.t[0] - w.a.x - t * dx, f.t[1] - w.a.y - t * dy);
}

TEST(SyntheticWorld, TheSameSeedGivesTheSameRunsAndCosines) {
  const SyntheticWorld a = SyntheticWorld::office_floor(), b = SyntheticWorld::office_floor(7);
  EXPECT_TRUE(same_frames(a.reference_run(), b.reference_run()));
  EXPECT_TRUE(same_frames(a.query_run(), b.query_run()));
  const SimulatedVisionLanguageSensor sa(a), sb(b);
  for (const SimFrame& f : a.query_run()) EXPECT_EQ(sa.cosines(f, true), sb.cosines(f, true)) << f.name;
  for (const SimFrame& f : a.reference_run()) EXPECT_EQ(sa.cosines(f, false), sa.cosines(f, false)) << f.name;
}

TEST(SyntheticWorld, OtherSeedsGiveOtherRunsAndOtherNoise) {
  const SyntheticWorld a = SyntheticWorld::office_floor(7), b = SyntheticWorld::office_floor(8);
  EXPECT_FALSE(same_frames(a.reference_run(), b.reference_run()));
  EXPECT_FALSE(same_frames(a.query_run(), b.query_run()));
  const SimulatedVisionLanguageSensor s11(a), s12(a, {.seed = 12});
  const SimFrame& f = a.reference_run()[0];
  EXPECT_NE(s11.cosines(f, false), s12.cosines(f, false));
  EXPECT_NE(s11.cosines(f, false), s11.cosines(f, true));  // the run is part of the noise's key
  SimFrame renamed = f;
  renamed.name = "other.png";
  EXPECT_NE(s11.cosines(f, false), s11.cosines(renamed, false));
}

TEST(SyntheticWorld, HasLandmarksRepeatedObjectsAndMovableObjects) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  std::map<std::string, int> unique_count;
  std::map<std::string, std::set<std::string>> rooms_of_repeated;
  int movable = 0;
  for (const WorldObject& o : world.objects()) {
    const std::string room = world.room_at(o.position[0], o.position[1]);
    EXPECT_FALSE(room.empty()) << o.label;
    EXPECT_GT(o.size, 0) << o.label;
    if (o.kind == ObjectKind::Movable) {
      ++movable;
      EXPECT_TRUE(distance(o.position, o.query_position) >= 2 ||
                  world.room_at(o.query_position[0], o.query_position[1]) != room)
          << o.label;
      EXPECT_FALSE(world.room_at(o.query_position[0], o.query_position[1]).empty()) << o.label;
    } else {
      EXPECT_EQ(o.position, o.query_position) << o.label;
    }
    if (o.kind == ObjectKind::StaticUnique) ++unique_count[o.label];
    if (o.kind == ObjectKind::Repeated) rooms_of_repeated[o.label].insert(room);
  }
  for (const auto& [label, count] : unique_count) {
    EXPECT_EQ(count, 1) << label;
    EXPECT_EQ(std::count_if(world.objects().begin(), world.objects().end(),
                            [&](const WorldObject& o) { return o.label == label; }),
              1)
        << label << " is unique, so no object of another kind may carry its label";
  }
  EXPECT_GE(unique_count.size(), 6u);
  // The counts synthetic_world.hpp pins.
  EXPECT_EQ(world.objects().size(), 93u);
  EXPECT_EQ(unique_count.size(), 26u);
  EXPECT_EQ(movable, 10);
  for (const char* landmark :
       {"projector screen", "whiteboard", "fire extinguisher", "living wall portrait", "exit sign", "dishwasher machine"})
    EXPECT_TRUE(unique_count.contains(landmark)) << landmark;
  for (const char* repeated : {"chair", "window", "door"}) EXPECT_GE(rooms_of_repeated[repeated].size(), 2u) << repeated;
  EXPECT_GE(movable, 6);
}

TEST(SyntheticWorld, LabelsAreEveryObjectLabelOnceAndTheDefaultListsOtherLabels) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  const std::vector<std::string>& labels = world.labels();
  EXPECT_EQ(std::set<std::string>(labels.begin(), labels.end()).size(), labels.size());
  std::set<std::string> present;
  for (const WorldObject& o : world.objects()) present.insert(o.label);
  for (std::size_t i = 0; i < present.size(); ++i) EXPECT_TRUE(present.contains(labels[i])) << "object labels come first";
  const std::vector<std::string> coco = data_labels("coco_labels.txt"), indoor = data_labels("indoor_labels.txt");
  ASSERT_EQ(coco.size(), 80u);
  // Like a real CLIP list (fmloc's default: COCO and the indoor labels), most labels name nothing
  // on the floor: every label of those lists but near-synonyms of objects on it and ceiling light.
  const std::set<std::string> left_out = {"office chair", "notice board", "shelf", "ceiling light"};
  std::set<std::string> defaults(coco.begin(), coco.end());
  defaults.insert(indoor.begin(), indoor.end());
  for (const std::string& label : defaults)
    EXPECT_EQ(std::find(labels.begin(), labels.end(), label) != labels.end(), !left_out.contains(label)) << label;
  for (const std::string& label : labels) EXPECT_TRUE(present.contains(label) || defaults.contains(label)) << label;
  EXPECT_EQ(labels.size(), 109u);  // as synthetic_world.hpp pins
  for (const char* label : {"chair", "cup", "laptop", "bottle", "refrigerator", "sink", "microwave", "dining table", "tv",
                            "potted plant", "clock"}) {
    EXPECT_TRUE(present.contains(label)) << label;
    EXPECT_NE(std::find(coco.begin(), coco.end(), label), coco.end()) << label;
  }
}

TEST(SyntheticWorld, RunsHaveTwoHundredReferenceAndOneHundredQueryFramesInAllRooms) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  ASSERT_EQ(world.reference_run().size(), 200u);
  ASSERT_EQ(world.query_run().size(), 100u);
  EXPECT_EQ(world.reference_run()[1].name, "ref_0001.png");
  EXPECT_EQ(world.query_run()[99].name, "query_0099.png");
  for (const auto* run : {&world.reference_run(), &world.query_run()}) {
    std::set<std::string> names, rooms;
    for (const SimFrame& f : *run) {
      names.insert(f.name);
      rooms.insert(f.room);
    }
    EXPECT_EQ(names.size(), run->size());
    EXPECT_EQ(rooms, (std::set<std::string>{"kitchen", "hallway", "conference room", "office"}));
  }
}

TEST(SyntheticWorld, EveryFrameIsInsideTheRoomItNamesAndClearOfTheWalls) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  for (const auto* run : {&world.reference_run(), &world.query_run()}) {
    for (const SimFrame& f : *run) {
      const auto room = std::find_if(world.rooms().begin(), world.rooms().end(), [&](const Room& r) { return r.name == f.room; });
      ASSERT_NE(room, world.rooms().end()) << f.name;
      EXPECT_TRUE(f.t[0] >= room->x0 && f.t[0] <= room->x1 && f.t[1] >= room->y0 && f.t[1] <= room->y1) << f.name;
      EXPECT_EQ(f.t[2], 1.2);
      EXPECT_EQ(f.q[0], 0);
      EXPECT_EQ(f.q[1], 0);
      EXPECT_NEAR(f.q[2] * f.q[2] + f.q[3] * f.q[3], 1, 1e-12);
      for (const WallSegment& w : world.walls()) EXPECT_GE(wall_distance(f, w), 0.3 - 1e-9) << f.name;
    }
  }
}

TEST(SyntheticWorld, QueriesAreHalfToOneAndAHalfMetresAndUpTo30DegreesOffTheReference) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  double sum_offset = 0, largest_turn = 0;
  for (const SimFrame& q : world.query_run()) {
    const SimFrame& ref = nearest(q, world.reference_run());
    const double offset = distance(q, ref);
    EXPECT_GE(offset, 0.5) << q.name;
    EXPECT_LE(offset, 1.5) << q.name;
    const double turn = std::abs(std::remainder(frame_yaw(q) - frame_yaw(ref), 2 * std::numbers::pi));
    EXPECT_LE(turn, 30 * degrees + 1e-9) << q.name;
    sum_offset += offset;
    largest_turn = std::max(largest_turn, turn);
  }
  // Drawn over the whole ranges, not bunched at one end.
  EXPECT_GT(sum_offset / 100, 0.7);
  EXPECT_LT(sum_offset / 100, 1.3);
  EXPECT_GT(largest_turn, 25 * degrees);
}

TEST(SyntheticWorld, ReferenceHeadingsFollowTheTour) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  const std::vector<SimFrame>& run = world.reference_run();
  int along = 0;
  for (std::size_t i = 0; i + 1 < run.size(); ++i) {
    const double direction = std::atan2(run[i + 1].t[1] - run[i].t[1], run[i + 1].t[0] - run[i].t[0]);
    along += std::abs(std::remainder(frame_yaw(run[i]) - direction, 2 * std::numbers::pi)) <= 5 * degrees + 1e-9;
  }
  EXPECT_GT(along, 170);  // all but the poses at a corner of the tour
}

TEST(SyntheticWorld, RoomAtNamesTheRoomOrNothing) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  EXPECT_EQ(world.room_at(4, 3), "kitchen");
  EXPECT_EQ(world.room_at(14, 3), "conference room");
  EXPECT_EQ(world.room_at(10, 8.5), "hallway");
  EXPECT_EQ(world.room_at(11, 13), "office");
  EXPECT_EQ(world.room_at(18, 13), "");
  EXPECT_EQ(world.room_at(-1, 3), "");
}

TEST(SyntheticWorld, WallsBlockTheViewExceptThroughDoors) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  EXPECT_TRUE(world.line_of_sight({4, 3}, {4, 9}));    // kitchen to hallway through the kitchen door
  EXPECT_FALSE(world.line_of_sight({2, 3}, {2, 9}));   // through the kitchen wall
  EXPECT_FALSE(world.line_of_sight({6, 3}, {10, 3}));  // kitchen to conference room
  EXPECT_TRUE(world.line_of_sight({11, 9}, {11, 14}));  // hallway to office through its door
  EXPECT_TRUE(world.line_of_sight({1, 1}, {7, 6}));    // inside one room
}

class SyntheticWorldSensor : public ::testing::Test {
 protected:
  const SyntheticWorld world = SyntheticWorld::office_floor();
  const SimulatedVisionLanguageSensor exact{world, {.noise_sigma = 0}};
  const float base = static_cast<float>(SensorOptions{}.base_cosine);

  float cosine(const SimFrame& frame, const std::string& label, bool query_run = false) const {
    return exact.cosines(frame, query_run)[index_of(exact.labels(), label)];
  }
};

TEST_F(SyntheticWorldSensor, ObjectsBehindBeyondRangeOutsideTheViewOrBehindWallsAddNothing) {
  // The projector screen hangs on the conference room's east wall at (19.95, 3.5).
  EXPECT_GT(cosine(camera(17, 3.5, 0), "projector screen"), base + 0.1);
  EXPECT_EQ(cosine(camera(17, 3.5, 180), "projector screen"), base);      // behind the camera
  EXPECT_GT(cosine(camera(12, 3.5, 0), "projector screen"), base);        // 7.96 m away
  EXPECT_EQ(cosine(camera(11.5, 3.5, 0), "projector screen"), base);      // 8.46 m away
  EXPECT_GT(cosine(camera(17, 3.5, 28), "projector screen"), base);       // 28 degrees off the axis
  EXPECT_EQ(cosine(camera(17, 3.5, 32), "projector screen"), base);       // outside the 60 degree view
  EXPECT_EQ(cosine(camera(17, 3.5, -32), "projector screen"), base);
  EXPECT_EQ(cosine(camera(19, 8.5, -80), "projector screen"), base);      // from the hallway, through the wall
  EXPECT_EQ(cosine(camera(17, 3.5, 0), "teddy bear"), base);               // nowhere on the floor
}

TEST_F(SyntheticWorldSensor, RoomsAreSeenThroughTheirDoors) {
  // The conference room table is at (14, 3.5), its door at (14, 7).
  EXPECT_GT(cosine(camera(14, 9.5, -90), "conference room table"), base + 0.05);
  EXPECT_EQ(cosine(camera(16.5, 9.5, -90), "conference room table"), base);  // the line crosses the wall
}

TEST_F(SyntheticWorldSensor, NearerObjectsScoreHigher) {
  const float near = cosine(camera(17, 3.5, 0), "projector screen");
  const float middle = cosine(camera(15, 3.5, 0), "projector screen");
  const float far = cosine(camera(13, 3.5, 0), "projector screen");
  EXPECT_GT(near, middle);
  EXPECT_GT(middle, far);
  EXPECT_GT(far, base);
  // A larger object at about the same distance looks larger: the office door (2 m, at (11, 10)) and
  // the fire extinguisher (0.5 m, at (7, 9.95)), seen from across the hallway.
  EXPECT_GT(cosine(camera(11, 7.3, 90), "door"), cosine(camera(7, 7.3, 90), "fire extinguisher"));
}

TEST_F(SyntheticWorldSensor, MovableObjectsAreAtTheirQueryPositionsInTheQueryRun) {
  // A laptop lies on the conference table at (12, 3.4) in the reference run; in the query run it is
  // in the office and the other laptop lies at the far end of the table, (16, 3.4).
  const SimFrame frame = camera(10, 3.4, 0);
  const float reference = cosine(frame, "laptop", false), query = cosine(frame, "laptop", true);
  EXPECT_GT(query, base);
  EXPECT_GT(reference, query);
  EXPECT_EQ(cosine(frame, "conference room table", false), cosine(frame, "conference room table", true));
}

TEST_F(SyntheticWorldSensor, CosinesAreClipLikeAndSoftmaxIsPeakedButNotOneHot) {
  const SimulatedVisionLanguageSensor sensor(world);
  std::vector<double> top_probabilities;
  for (const bool query_run : {false, true}) {
    for (const SimFrame& f : query_run ? world.query_run() : world.reference_run()) {
      const std::vector<float> c = sensor.cosines(f, query_run);
      ASSERT_EQ(c.size(), sensor.labels().size());
      const float top = *std::max_element(c.begin(), c.end());
      double sum = 0;
      for (const float v : c) {
        EXPECT_GE(v, 0.1f) << f.name;
        EXPECT_LE(v, 0.35f) << f.name;
        sum += std::exp(sensor.logit_scale_exp() * (v - top));
      }
      top_probabilities.push_back(1 / sum);
    }
  }
  std::sort(top_probabilities.begin(), top_probabilities.end());
  const double median = top_probabilities[top_probabilities.size() / 2];
  EXPECT_GT(median, 10.0 / static_cast<double>(sensor.labels().size()));
  EXPECT_LT(median, 0.9);
}

TEST_F(SyntheticWorldSensor, NoiseHasTheConfiguredSpread) {
  const SimulatedVisionLanguageSensor sensor(world);
  const std::size_t bed = index_of(sensor.labels(), "bed");
  double sum = 0, sum_squares = 0;
  for (const SimFrame& f : world.reference_run()) {
    const double v = sensor.cosines(f, false)[bed] - base;
    sum += v;
    sum_squares += v * v;
  }
  const double mean = sum / 200, sigma = std::sqrt(sum_squares / 200 - mean * mean);
  EXPECT_NEAR(mean, 0, 0.003);
  EXPECT_NEAR(sigma, 0.01, 0.002);
}

TEST_F(SyntheticWorldSensor, TheMostSimilarReferenceIsUsuallyNearby) {
  // What FM-Loc relies on: a query's cosine vector is most like those of the references near it.
  const SimulatedVisionLanguageSensor sensor(world);
  std::vector<std::vector<float>> references;
  for (const SimFrame& f : world.reference_run()) references.push_back(sensor.cosines(f, false));
  int within_3m = 0;
  for (const SimFrame& q : world.query_run()) {
    const std::vector<float> c = sensor.cosines(q, true);
    std::size_t best = 0;
    double best_distance = INFINITY;
    for (std::size_t r = 0; r < references.size(); ++r) {
      double d = 0;
      for (std::size_t l = 0; l < c.size(); ++l) d += (c[l] - references[r][l]) * (c[l] - references[r][l]);
      if (d < best_distance) best_distance = d, best = r;
    }
    within_3m += distance(q, world.reference_run()[best]) <= 3;
  }
  // More than half of the queries.
  EXPECT_GT(2 * within_3m, static_cast<int>(world.query_run().size())) << within_3m << " of " << world.query_run().size();
}

TEST(SyntheticWorldSensorOptions, OutOfRangeOptionsAreErrors) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  EXPECT_THROW(SimulatedVisionLanguageSensor(world, {.fov_deg = 0}), Error);
  EXPECT_THROW(SimulatedVisionLanguageSensor(world, {.fov_deg = 400}), Error);
  EXPECT_THROW(SimulatedVisionLanguageSensor(world, {.max_range_m = -1}), Error);
  EXPECT_THROW(SimulatedVisionLanguageSensor(world, {.noise_sigma = -0.01}), Error);
  EXPECT_THROW(SimulatedVisionLanguageSensor(world, {.saturation_rad = 0}), Error);
  EXPECT_THROW(SimulatedVisionLanguageSensor(world, {.room_gain = -0.01}), Error);
}

}  // namespace
}  // namespace fmloc
