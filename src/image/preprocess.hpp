#pragma once
// CLIP's image preprocessing, clip._transform(size) of openai/CLIP with torchvision 0.14 and
// Pillow 9.4: Resize(size, BICUBIC), CenterCrop(size), convert("RGB"), ToTensor, Normalize. The
// output is bit-identical to it.
#include <array>

#include "fmloc/image.hpp"
#include "image/image.hpp"

namespace fmloc {

struct PreprocessSpec {
  int size = 224;  // the model's input side
  ImageNormalization normalization;
};

// torchvision 0.14's CenterCrop(size) in the image's own mode: the offsets are
// int(round((side - size) / 2)), Python rounding halves to even; a side shorter than `size` is
// first padded with zeros (palette index 0 for P), the smaller half on the left / top.
Image center_crop(const Image& in, int size);

// Pillow's convert("RGB"): L and LA copy gray to R, G and B; P looks up the palette; RGBA and LA
// drop alpha without compositing; CMYK uses Pillow's cmyk2rgb.
Image to_rgb(const Image& in);

// Writes 3 * size * size floats, channel-major (CHW): the model input for a decoded image.
void preprocess_image(const Image& decoded, const PreprocessSpec& spec, float* chw_out);

}  // namespace fmloc
