#pragma once
// Opens the vision-language model a --model names: a CLIP folder, a Hugging Face repository id
// already pulled into the cache (fmloc models pull; a folder of that name wins), or
// "synthetic:office-floor" for the synthetic world's simulated sensor.
#include <memory>
#include <string>

#include "descriptor/scene_encoder.hpp"
#include "fmloc/clip.hpp"

namespace fmloc {

std::unique_ptr<SceneEncoder> open_scene_encoder(const std::string& model, const ClipOptions& options);

}  // namespace fmloc
