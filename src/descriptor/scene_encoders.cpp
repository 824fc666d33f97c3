#include "descriptor/scene_encoders.hpp"

#include "descriptor/clip_scene_encoder.hpp"
#include "hub/hub_client.hpp"
#include "sim/simulated_scene_encoder.hpp"

namespace fmloc {

std::unique_ptr<SceneEncoder> open_scene_encoder(const std::string& model, const ClipOptions& options) {
  if (model.starts_with(kSyntheticModelPrefix)) return make_simulated_scene_encoder(model);
  return std::make_unique<ClipSceneEncoder>(resolve_model_dir(model), options);
}

}  // namespace fmloc
