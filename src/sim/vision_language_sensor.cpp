#include "sim/vision_language_sensor.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numbers>
#include <string_view>

#include "fmloc/core.hpp"
#include "sim/sim_hash.hpp"

namespace fmloc {
namespace {

// A standard normal value that depends on the key alone (Box-Muller on two hashes of it).
double gaussian(std::uint64_t key) {
  const double u1 = (static_cast<double>(splitmix64(key) >> 11) + 1) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(splitmix64(key ^ 0x5bd1e995ull) >> 11) * 0x1.0p-53;
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

void require(bool ok, const char* what, double value) {
  if (!ok) throw Error(fmt::format("simulated vision-language sensor: {}, got {}", what, value));
}

}  // namespace

SimulatedVisionLanguageSensor::SimulatedVisionLanguageSensor(const SyntheticWorld& world, SensorOptions options)
    : world_(world), options_(options) {
  require(options.fov_deg > 0 && options.fov_deg <= 360, "fov_deg must be in (0, 360]", options.fov_deg);
  require(options.max_range_m > 0, "max_range_m must be positive", options.max_range_m);
  require(options.noise_sigma >= 0, "noise_sigma must not be negative", options.noise_sigma);
  require(options.saturation_rad > 0, "saturation_rad must be positive", options.saturation_rad);
  require(options.room_gain >= 0, "room_gain must not be negative", options.room_gain);
  const std::vector<std::string>& labels = world_.labels();
  for (const WorldObject& o : world_.objects())
    label_of_object_.push_back(static_cast<std::size_t>(std::find(labels.begin(), labels.end(), o.label) - labels.begin()));
}

std::vector<float> SimulatedVisionLanguageSensor::cosines(const SimFrame& frame, bool query_run) const {
  const double yaw = frame_yaw(frame);
  const double half_fov = options_.fov_deg / 2 * std::numbers::pi / 180;
  std::vector<double> apparent(labels().size(), 0.0);
  for (std::size_t i = 0; i < world_.objects().size(); ++i) {
    const WorldObject& o = world_.objects()[i];
    const auto& p = o.position_in(query_run);
    const double dx = p[0] - frame.t[0], dy = p[1] - frame.t[1], dz = p[2] - frame.t[2];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (d > options_.max_range_m || std::abs(std::remainder(std::atan2(dy, dx) - yaw, 2 * std::numbers::pi)) > half_fov ||
        !world_.line_of_sight({frame.t[0], frame.t[1]}, {p[0], p[1]}))
      continue;
    double& a = apparent[label_of_object_[i]];
    a = std::max(a, 2 * std::atan(o.size / (2 * d)));
  }
  std::vector<float> out(apparent.size());
  for (std::size_t l = 0; l < out.size(); ++l)
    out[l] = static_cast<float>(options_.base_cosine + options_.gain * (1 - std::exp(-apparent[l] / options_.saturation_rad)) +
                                noise(frame, query_run, labels()[l]));
  return out;
}

std::vector<float> SimulatedVisionLanguageSensor::room_cosines(const SimFrame& frame, bool query_run) const {
  std::vector<float> out;
  for (const Room& room : world_.rooms())
    out.push_back(static_cast<float>(options_.base_cosine + (room.name == frame.room ? options_.room_gain : 0.0) +
                                     noise(frame, query_run, room.name)));
  return out;
}

float SimulatedVisionLanguageSensor::unseen_cosine(const SimFrame& frame, bool query_run, std::string_view text) const {
  return static_cast<float>(options_.base_cosine + noise(frame, query_run, text));
}

double SimulatedVisionLanguageSensor::noise(const SimFrame& frame, bool query_run, std::string_view text) const {
  const std::uint64_t frame_key = splitmix64(options_.seed ^ splitmix64(fnv1a(frame.name) + query_run));
  return options_.noise_sigma * gaussian(frame_key ^ fnv1a(text));
}

}  // namespace fmloc
