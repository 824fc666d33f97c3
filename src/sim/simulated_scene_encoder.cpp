#include "sim/simulated_scene_encoder.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <optional>
#include <set>
#include <system_error>

#include "fmloc/core.hpp"
#include "sim/sim_hash.hpp"
#include "sim/simulated_local_scores.hpp"

namespace fmloc {
namespace {

int index_in(const std::vector<std::string>& names, std::string_view name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

// FNV-1a of everything that makes the world: objects and both runs, numbers in their shortest
// exact form. Two worlds with the same fingerprint give the same cosines.
std::uint64_t world_fingerprint(const SyntheticWorld& world) {
  std::string text;
  for (const WorldObject& o : world.objects())
    text += fmt::format("{}|{}|{}|{}|{}\n", o.label, static_cast<int>(o.kind), fmt::join(o.position, ","),
                        fmt::join(o.query_position, ","), o.size);
  for (const auto* run : {&world.reference_run(), &world.query_run()})
    for (const SimFrame& f : *run) text += fmt::format("{}|{}|{}|{}\n", f.name, fmt::join(f.t, ","), fmt::join(f.q, ","), f.room);
  return fnv1a(text);
}

std::string run_span(const std::vector<SimFrame>& run) {
  return run.empty() ? "none" : fmt::format("{}..{}", run.front().name, run.back().name);
}

}  // namespace

SimulatedSceneEncoder::SimulatedSceneEncoder(const SyntheticWorld& world, SensorOptions options)
    : world_(world), options_(options), sensor_(world, options) {
  for (std::size_t i = 0; i < world_.reference_run().size(); ++i) frames_.emplace(world_.reference_run()[i].name, FrameRef{i, false});
  for (std::size_t i = 0; i < world_.query_run().size(); ++i) frames_.emplace(world_.query_run()[i].name, FrameRef{i, true});

  // A room's own static labels: those whose non-movable instances all stand in that room.
  const std::vector<std::string>& labels = world_.labels();
  std::vector<std::set<std::string>> rooms_of_label(labels.size());
  for (const WorldObject& o : world_.objects())
    if (o.kind != ObjectKind::Movable)
      rooms_of_label[static_cast<std::size_t>(index_in(labels, o.label))].insert(world_.room_at(o.position[0], o.position[1]));
  const int dim = embedding_dim();
  for (std::size_t r = 0; r < world_.rooms().size(); ++r) {
    std::vector<std::size_t> own;
    for (std::size_t l = 0; l < labels.size(); ++l)
      if (rooms_of_label[l] == std::set<std::string>{world_.rooms()[r].name}) own.push_back(l);
    std::vector<float> text(static_cast<std::size_t>(dim), 0.0f);
    text[labels.size() + r] = room_axis_weight;
    for (const std::size_t l : own) text[l] = room_objects_weight / static_cast<float>(own.size());
    float norm = 0;
    for (const float v : text) norm += v * v;
    for (float& v : text) v /= std::sqrt(norm);
    room_texts_.push_back(std::move(text));
  }
}

std::string SimulatedSceneEncoder::identity() const {
  return fmt::format(
      "{} world={:016x} sensor-seed={} fov={} range={} noise={} base={} gain={} saturation={} room-gain={} hashed-dims={}",
      kSyntheticModel, world_fingerprint(world_), options_.seed, options_.fov_deg, options_.max_range_m, options_.noise_sigma,
      options_.base_cosine, options_.gain, options_.saturation_rad, options_.room_gain, hashed_dims);
}

int SimulatedSceneEncoder::embedding_dim() const {
  return static_cast<int>(world_.labels().size() + world_.rooms().size()) + hashed_dims;
}

Matrix SimulatedSceneEncoder::encode_labels(std::span<const std::string> labels, std::string_view /*prompt_template*/) {
  const std::size_t label_count = world_.labels().size(), room_count = world_.rooms().size();
  Matrix out(static_cast<int>(labels.size()), embedding_dim());
  for (std::size_t i = 0; i < labels.size(); ++i) {
    float* row = out.row(static_cast<int>(i));
    const auto room = std::ranges::find(world_.rooms(), labels[i], &Room::name);
    if (const int l = index_in(world_.labels(), labels[i]); l >= 0)
      row[l] = 1;
    else if (room != world_.rooms().end())
      std::ranges::copy(room_texts_[static_cast<std::size_t>(room - world_.rooms().begin())], row);
    else
      row[label_count + room_count + fnv1a(labels[i]) % hashed_dims] = 1;
  }
  return out;
}

Matrix SimulatedSceneEncoder::encode_frames(std::span<const ImageInput> frames) {
  const std::size_t label_count = world_.labels().size(), room_count = world_.rooms().size();
  Matrix out(static_cast<int>(frames.size()), embedding_dim());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto it = frames_.find(frames[i].name());
    if (it == frames_.end())
      throw Error(fmt::format("simulated scene encoder: '{}' is not a frame of the synthetic world {} (its frames are {} and {})",
                              frames[i].name(), kSyntheticModel, run_span(world_.reference_run()), run_span(world_.query_run())));
    const bool query_run = it->second.query_run;
    const SimFrame& frame = (query_run ? world_.query_run() : world_.reference_run())[it->second.index];
    float* row = out.row(static_cast<int>(i));
    std::ranges::copy(sensor_.cosines(frame, query_run), row);
    std::ranges::copy(sensor_.room_cosines(frame, query_run), row + label_count);
    for (int h = 0; h < hashed_dims; ++h)
      row[label_count + room_count + h] = sensor_.unseen_cosine(frame, query_run, fmt::format("hashed axis {}", h));
  }
  return out;
}

std::unique_ptr<LocalScores> SimulatedSceneEncoder::simulated_local_scores(std::span<const std::string> queries,
                                                                          std::span<const std::string> references) const {
  return std::make_unique<SimulatedLocalScores>(world_, queries, references,
                                                LocalSensorOptions{.seed = options_.seed + kLocalSeedOffset});
}

namespace {

constexpr std::string_view kSensorSeedField = ",sensor-seed=";

// The sensor seed a spec names after its world (kSyntheticModel,sensor-seed=N), if any.
std::optional<std::uint64_t> spec_sensor_seed(std::string_view model_spec) {
  const auto fail = [&](const char* why) {
    return Error(fmt::format("model '{}': {} (the synthetic models are {} and {}N)", model_spec, why, kSyntheticModel,
                             std::string(kSyntheticModel) + std::string(kSensorSeedField)));
  };
  if (!model_spec.starts_with(kSyntheticModelPrefix)) throw fail("not a synthetic model");
  if (model_spec == kSyntheticModel) return std::nullopt;
  const std::string_view seeded = std::string_view(kSyntheticModel);
  if (!model_spec.starts_with(seeded) || !model_spec.substr(seeded.size()).starts_with(kSensorSeedField))
    throw fail("no such synthetic world");
  const std::string_view digits = model_spec.substr(seeded.size() + kSensorSeedField.size());
  std::uint64_t seed = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), seed);
  if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size())
    throw fail("the sensor seed is not a non-negative integer");
  return seed;
}

}  // namespace

std::unique_ptr<SimulatedSceneEncoder> make_simulated_scene_encoder(std::string_view model_spec, SensorOptions options) {
  if (const auto seed = spec_sensor_seed(model_spec)) options.seed = *seed;
  return std::make_unique<SimulatedSceneEncoder>(synthetic_world(model_spec), options);
}

SyntheticWorld synthetic_world(std::string_view model_spec) {
  spec_sensor_seed(model_spec);
  return SyntheticWorld::office_floor(7);
}

std::string synthetic_model(std::uint64_t sensor_seed) {
  return fmt::format("{}{}{}", kSyntheticModel, kSensorSeedField, sensor_seed);
}

void write_synthetic_sequences(const SyntheticWorld& world, const std::filesystem::path& dir) {
  for (const auto& [name, run] : {std::pair{"reference", &world.reference_run()}, std::pair{"query", &world.query_run()}}) {
    const std::filesystem::path folder = dir / name;
    std::error_code ec;
    std::filesystem::create_directories(folder, ec);
    if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", folder.string(), ec.message()));
    std::vector<Frame> frames;
    for (const SimFrame& f : *run) frames.push_back({f.name, folder / f.name, Pose{f.t, f.q}, f.room});
    write_poses_csv(folder / "poses.csv", frames);
  }
}

}  // namespace fmloc
