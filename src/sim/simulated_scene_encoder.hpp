#pragma once
// The simulated vision-language sensor as a SceneEncoder, so that the descriptor, map, matching and
// evaluation code runs on the synthetic world exactly as on CLIP. Users name it by the model spec
// "synthetic:office-floor" (SyntheticWorld::office_floor(7) with the default sensor options).
//
// Embedding space: one axis per world label, then one per room of the world, then hashed_dims
// hashed axes.
//  * Text of a world label: its unit axis.
//  * Text of a room of the world: normalize(0.8 e_room + 0.6 m), m the mean of the axes of the
//    room's own static labels (the labels of its non-movable objects that no other room has: its
//    landmarks, and e.g. the office's desks and monitors). So a room's name is near the objects seen
//    only there, as a language model's room proposals need, and orthogonal to other rooms' names.
//  * Any other text (an unknown object, a room the world lacks such as "bathroom"): the unit axis
//    hashed_dims picks by FNV-1a of the text, so it scores the base cosine plus noise.
//  Texts match labels and room names exactly (case and spaces included). prompt_template is
//  ignored: the sensor scores labels, not prompts.
//  * Image of a frame: on each label axis the sensor's cosine for that label, on each room axis its
//    room cosine, on each hashed axis base_cosine plus noise. Not normalised: its dot product with a
//    text embedding is the cosine itself (with a label's, exactly the sensor's cosine).
// Frames are looked up by ImageInput::name among the world's reference and query runs ("ref_0000.png",
// "query_0000.png"); their files, poses and rooms are not read. Its simulated local features are
// seeded with the sensor's seed + kLocalSeedOffset (13 for the default 11), so one sensor seed
// draws both kinds of noise.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "descriptor/scene_encoder.hpp"
#include "sim/synthetic.hpp"
#include "sim/synthetic_world.hpp"
#include "sim/vision_language_sensor.hpp"

namespace fmloc {

inline constexpr std::string_view kSyntheticModelPrefix = "synthetic:";

class SimulatedSceneEncoder : public SceneEncoder {
 public:
  static constexpr int hashed_dims = 64;
  static constexpr std::uint64_t kLocalSeedOffset = 2;
  static constexpr float room_axis_weight = 0.8f, room_objects_weight = 0.6f;

  // Throws fmloc::Error for sensor options outside their ranges.
  explicit SimulatedSceneEncoder(const SyntheticWorld& world, SensorOptions options = {});

  // kSyntheticModel, a fingerprint of the world's objects and runs, and every sensor option.
  std::string identity() const override;
  int embedding_dim() const override;
  float logit_scale_exp() const override { return sensor_.logit_scale_exp(); }
  bool reads_image_files() const override { return false; }
  int batch_size() const override { return 64; }  // any size does as well: frames are scored one by one

  Matrix encode_labels(std::span<const std::string> labels, std::string_view prompt_template) override;
  // Throws fmloc::Error naming a frame that is in neither run of the world.
  Matrix encode_frames(std::span<const ImageInput> frames) override;
  // SimulatedLocalScores of the world (sim/simulated_local_scores.hpp).
  std::unique_ptr<LocalScores> simulated_local_scores(std::span<const std::string> queries,
                                                      std::span<const std::string> references) const override;

  const SyntheticWorld& world() const { return world_; }

 private:
  struct FrameRef {
    std::size_t index;  // into the run
    bool query_run;
  };

  SyntheticWorld world_;
  SensorOptions options_;
  SimulatedVisionLanguageSensor sensor_;
  std::unordered_map<std::string, FrameRef> frames_;  // by name
  std::vector<std::vector<float>> room_texts_;         // per room: its text embedding
};

// The encoder a "synthetic:..." model spec names: kSyntheticModel, or synthetic_model(seed) for the
// same world with another sensor seed (which replaces options.seed). Throws fmloc::Error for any
// other spec.
std::unique_ptr<SimulatedSceneEncoder> make_simulated_scene_encoder(std::string_view model_spec, SensorOptions options = {});
// The world such a spec names, with the same errors.
SyntheticWorld synthetic_world(std::string_view model_spec);

// Writes the world's runs as sequence folders dir/reference and dir/query, each a poses.csv with
// image, pose and room columns (no image files: the simulator needs none).
void write_synthetic_sequences(const SyntheticWorld& world, const std::filesystem::path& dir);

}  // namespace fmloc
