#pragma once
// The synthetic world of library fmloc_sim (internal: not part of fmloc::fmloc): a simulated office floor
// and a simulated vision-language sensor that stands in for CLIP, so that every stage runs without
// weights (fmloc demo, the tests). Its numbers show the pipeline working, not how well CLIP
// localizes.
//
// A program that links fmloc_sim knows "synthetic:..." models from its start: fmloc_sim registers
// them with the model registry itself.
//
//   const fmloc::SyntheticSequences world = fmloc::write_synthetic_world("demo");
//   fmloc::build_map(world.reference, "demo/map.sqlite", {.model = fmloc::kSyntheticModel, .labels = ...});
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace fmloc {

// The model name of the simulated sensor on the office floor.
inline constexpr const char* kSyntheticModel = "synthetic:office-floor";

// The same floor seen by a sensor with another noise seed (the vision-language and the local-feature
// noise): "synthetic:office-floor,sensor-seed=N". kSyntheticModel's sensor seed is 11.
std::string synthetic_model(std::uint64_t sensor_seed);

struct SyntheticSequences {
  std::filesystem::path reference, query;  // sequence folders: poses.csv without image files
  std::vector<std::string> labels;         // the world's object labels
};

// Writes the office floor's reference and query runs under dir (reference/, query/).
SyntheticSequences write_synthetic_world(const std::filesystem::path& dir);

}  // namespace fmloc
