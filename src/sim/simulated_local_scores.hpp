#pragma once
// A stand-in for a local-feature matcher (ORB + RANSAC, Patch-NetVLAD) on the synthetic world, so
// that local and joint matching run there as on real images. The walls carry texture: a point
// every texture_spacing_m along every wall segment. A view detects a point when the point is
// within range and field of view and no other wall hides it, and then only with probability
// detection_rate (a pure function of seed, frame and point). Two views match a point that both
// detect, seen from directions at most max_view_angle_deg apart and at distances at most
// max_scale_ratio apart (what keypoint descriptors tolerate); S_pat is the number of matched
// points plus a few chance inliers (0 to chance_inliers, from the pair's hash). So S_pat is high
// for views of the same walls from nearby poses and falls with viewpoint change, as real inlier
// counts do, and hallways score as well as rooms full of objects.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "features/local_scores.hpp"
#include "sim/synthetic_world.hpp"

namespace fmloc {

struct LocalSensorOptions {
  double fov_deg = 60;
  double max_range_m = 8;
  double texture_spacing_m = 0.25;
  double detection_rate = 0.7;
  double max_view_angle_deg = 35;
  double max_scale_ratio = 2;
  int chance_inliers = 4;
  std::uint64_t seed = 13;
};

class SimulatedLocalScores : public LocalScores {
 public:
  // Frames by name among the world's query run (queries) and reference run (references); a name
  // that is not one of the world's frames is an error naming it.
  SimulatedLocalScores(const SyntheticWorld& world, std::span<const std::string> query_names,
                       std::span<const std::string> reference_names, LocalSensorOptions options = {});
  bool covers_every_reference() const override { return false; }
  double score(int query, int reference) const override;

 private:
  // A point one view detects, with the direction and distance it is seen from.
  struct Sighting {
    int point;
    double bearing;  // world angle from the point to the camera
    double distance;
  };
  LocalSensorOptions options_;
  std::vector<std::vector<Sighting>> queries_, references_;  // sorted by point
  std::vector<std::uint64_t> query_keys_, reference_keys_;   // hashes of the frame names
};

}  // namespace fmloc
