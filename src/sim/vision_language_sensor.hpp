#pragma once
// A stand-in for CLIP on the synthetic world: for a camera pose it gives, per label of
// world.labels(), the cosine similarity CLIP would give between the image and "a photo of a
// {label}", so that softmax, top-k, matching and evaluation run on it unchanged.
//
//   cosine(label) = base_cosine + gain * (1 - exp(-angle / saturation_rad)) + noise
//
// where angle = 2 atan(size / (2 d)) is the apparent size of the largest-looking visible instance of
// the label (d the 3-D distance from the camera to the object's centre; 0 when none is visible) and
// noise ~ N(0, noise_sigma^2) is a pure function of (seed, frame name, label, run). An instance is
// visible when it is at most max_range_m away, its bearing is within fov_deg / 2 of the camera's
// heading (horizontally; height does not matter), and no wall crosses the line from the camera to
// it, i.e. it is in the camera's room or seen through a door opening. Movable objects are at their
// query positions in the query run. The defaults give CLIP-like cosines of 0.15-0.30 plus noise,
// and a softmax at CLIP's logit scale that puts most but not all of its mass on the top few labels.
//
// Rooms: room_cosines gives what "a photo of a {room}" scores beyond the objects in view (the look
// of the room itself), base_cosine + room_gain in the camera's room and base_cosine elsewhere, plus
// the same kind of noise; unseen_cosine gives base_cosine plus noise for any other text. With the
// default room_gain, SimulatedSceneEncoder's room texts put the camera's room first among the four
// in about 90% of the frames (FM-Loc reports 84-89% on real data).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sim/synthetic_world.hpp"

namespace fmloc {

struct SensorOptions {
  double fov_deg = 60;           // horizontal field of view
  double max_range_m = 8;
  double noise_sigma = 0.01;
  double base_cosine = 0.15;     // a label that is not in view
  double gain = 0.15;            // what an object filling the view adds
  double saturation_rad = 0.1;   // the apparent size (rad) at which 63% of the gain is reached
  std::uint64_t seed = 11;
  double room_gain = 0.02;       // what being in a room adds to the cosine of its name
};

class SimulatedVisionLanguageSensor {
 public:
  // Throws fmloc::Error for options outside their ranges.
  explicit SimulatedVisionLanguageSensor(const SyntheticWorld& world, SensorOptions options = {});

  const std::vector<std::string>& labels() const { return world_.labels(); }
  // One cosine per label, in the order of labels(); identical for identical arguments.
  std::vector<float> cosines(const SimFrame& frame, bool query_run) const;
  // One cosine per room, in the order of the world's rooms(); identical for identical arguments.
  std::vector<float> room_cosines(const SimFrame& frame, bool query_run) const;
  // base_cosine plus the noise of this frame and text: the cosine of a text that names nothing in view.
  float unseen_cosine(const SimFrame& frame, bool query_run, std::string_view text) const;
  // exp(logit_scale) of openai's CLIP models: logits = 100 * cosine.
  float logit_scale_exp() const { return 100.0f; }

 private:
  SyntheticWorld world_;
  SensorOptions options_;
  std::vector<std::size_t> label_of_object_;  // index into labels() per object

  double noise(const SimFrame& frame, bool query_run, std::string_view text) const;
};

}  // namespace fmloc
