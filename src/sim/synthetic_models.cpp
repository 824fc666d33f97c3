// sim/synthetic.hpp: the synthetic world for every fmloc call of a program that links fmloc_sim.
#include "sim/synthetic.hpp"

#include "descriptor/scene_encoders.hpp"
#include "sim/simulated_scene_encoder.hpp"

namespace fmloc {

namespace {

// The hook: linking fmloc_sim (an object library, so this file is always linked) makes
// "synthetic:..." models known before main, to the one registry of the program.
const bool registered = [] {
  register_scene_encoder_scheme(std::string(kSyntheticModelPrefix),
                                [](const std::string& model) { return make_simulated_scene_encoder(model); });
  return true;
}();

}  // namespace

SyntheticSequences write_synthetic_world(const std::filesystem::path& dir) {
  const SyntheticWorld world = synthetic_world(kSyntheticModel);
  write_synthetic_sequences(world, dir);
  return {dir / "reference", dir / "query", world.labels()};
}

}  // namespace fmloc
