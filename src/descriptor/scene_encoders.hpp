#pragma once
// Vision-language models that are not CLIP folders, named by a prefix ("synthetic:" for the
// synthetic world's simulated sensor) and registered by the library that provides them, so that
// this library needs no knowledge of them (fmloc_sim registers its simulated models).
#include <functional>
#include <memory>
#include <string>

#include "descriptor/scene_encoder.hpp"

namespace fmloc {

// Opens the encoder a model name with the scheme's prefix names; throws fmloc::Error for a name it
// does not know.
using SceneEncoderFactory = std::function<std::unique_ptr<SceneEncoder>(const std::string& model)>;

// Registers (or replaces) the factory of the models whose names start with prefix. Thread safe.
void register_scene_encoder_scheme(const std::string& prefix, SceneEncoderFactory factory);
// The factory of the scheme whose prefix the model name starts with; empty for any other name.
SceneEncoderFactory find_scene_encoder_scheme(const std::string& model);

}  // namespace fmloc
