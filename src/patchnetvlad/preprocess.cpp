#include "patchnetvlad/preprocess.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "fmloc/core.hpp"
#include "image/preprocess.hpp"
#include "image/resize.hpp"
#include "io/log.hpp"

namespace fmloc {

Image patchnetvlad_resized(const Image& decoded, int width, int height, const std::string& name) {
  const Image* rgb = &decoded;
  Image converted;
  if (decoded.mode != ColorMode::RGB) {
    log_warning(fmt::format("{}: a {} image, converted to RGB (the official Patch-NetVLAD code cannot read it)",
                            printable(name), mode_name(decoded.mode)));
    converted = to_rgb(decoded);
    rgb = &converted;
  }
  if (width <= 0 || height <= 0) return *rgb;  // input_transform resizes only when both are set
  return resize(*rgb, width, height, ResampleFilter::Bilinear);
}

void patchnetvlad_normalize(const Image& rgb, PatchNetVladInput& input) {
  if (rgb.mode != ColorMode::RGB || !rgb.consistent()) throw std::invalid_argument("patchnetvlad_normalize: not an RGB image");
  // torchvision's ImageNet statistics, as float32.
  constexpr float kMean[3] = {0.485f, 0.456f, 0.406f}, kStd[3] = {0.229f, 0.224f, 0.225f};
  input.width = rgb.width;
  input.height = rgb.height;
  const std::size_t plane = std::size_t(rgb.width) * rgb.height;
  input.chw.resize(3 * plane);
  for (int c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < plane; ++i)
      input.chw[c * plane + i] = (static_cast<float>(rgb.pixels[i * 3 + c]) / 255.0f - kMean[c]) / kStd[c];
}

}  // namespace fmloc
