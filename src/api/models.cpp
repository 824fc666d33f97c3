// Which vision-language model a name means.
#include <fmt/format.h>

#include "api/internal.hpp"
#include "descriptor/clip_scene_encoder.hpp"
#include "descriptor/scene_encoders.hpp"
#include "fmloc/hub.hpp"

namespace fmloc {

std::unique_ptr<SceneEncoder> open_model(const std::string& model, const ClipOptions& options) {
  if (const SceneEncoderFactory factory = find_scene_encoder_scheme(model)) return factory(model);
  if (model.empty()) throw Error("no model given (a CLIP model folder or a pulled Hugging Face repository id)");
  return std::make_unique<ClipSceneEncoder>(resolve_model_dir(model), options);
}

bool is_simulated_model(const std::string& model) { return static_cast<bool>(find_scene_encoder_scheme(model)); }

std::unique_ptr<SceneEncoder> open_map_model(const LoadedMap& map, const std::optional<std::string>& model,
                                             const ClipOptions& options, bool allow_precision_mismatch,
                                             const char* owner) {
  if (options.precision != map.settings.precision && !allow_precision_mismatch)
    throw Error(fmt::format("the map {} was built at {} precision, and {}::engine.precision asks for {}: its embeddings "
                            "would differ from the map's by the rounding ({}::allow_precision_mismatch accepts that)",
                            map.file.string(), precision_name(map.settings.precision), owner,
                            precision_name(options.precision), owner));
  const std::string source = model.value_or(map.settings.model_source);
  std::unique_ptr<SceneEncoder> encoder = open_model(source, options);
  if (encoder->identity() != map.settings.encoder_identity)
    throw Error(fmt::format("model {} is not the one the map {} was built with ({} against the map's {})", source,
                            map.file.string(), encoder->identity(), map.settings.encoder_identity));
  return encoder;
}


}  // namespace fmloc
