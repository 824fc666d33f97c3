#pragma once
// Patch-NetVLAD's input, as the official PlaceDataset gives it: torchvision 0.14's
// Resize((H, W)) (Pillow 9.4's BILINEAR, bit for bit), ToTensor and ImageNet's Normalize.
#include <string>
#include <vector>

#include "image/image.hpp"

namespace fmloc {

// The network input of one image: 3 x height x width floats, channels first.
struct PatchNetVladInput {
  int width = 0, height = 0;
  std::vector<float> chw;
};

// The decoded image in RGB, resized to exactly width x height (its own size when either is 0). The official
// loader never converts to RGB, so grey, palette and RGBA images crash it; they are converted here,
// and `name` is named in a warning saying so. EXIF orientation is not applied, as there.
Image patchnetvlad_resized(const Image& decoded, int width, int height, const std::string& name);

// (u8 / 255 - mean) / std in float32, a division as torchvision's Normalize does it.
void patchnetvlad_normalize(const Image& rgb, PatchNetVladInput& input);

}  // namespace fmloc
