// fmloc/synthetic.hpp: the synthetic world for every fmloc call.
#include "fmloc/synthetic.hpp"

#include "descriptor/scene_encoders.hpp"
#include "sim/simulated_scene_encoder.hpp"

namespace fmloc {

void register_synthetic_models() {
  register_scene_encoder_scheme(std::string(kSyntheticModelPrefix),
                                [](const std::string& model) { return make_simulated_scene_encoder(model); });
}

SyntheticSequences write_synthetic_world(const std::filesystem::path& dir) {
  const SyntheticWorld world = synthetic_world(kSyntheticModel);
  write_synthetic_sequences(world, dir);
  return {dir / "reference", dir / "query", world.labels()};
}

}  // namespace fmloc
