#pragma once
// Resizing exactly as torchvision 0.14's Resize(size, BICUBIC or BILINEAR) does it on a PIL image
// with Pillow 9.4: separable fixed-point filtering with antialiasing, horizontal pass first, NEAREST
// for palette images, premultiplied alpha for RGBA and LA. Every output byte equals Pillow's.
#include "image/image.hpp"

namespace fmloc {

struct ImageSize {
  int width = 0, height = 0;
  bool operator==(const ImageSize&) const = default;
};

// A rectangle of pixels; it may reach outside an image (see crop).
struct Region {
  int left = 0, top = 0, width = 0, height = 0;
};

// torchvision's size for Resize(size): the shorter side becomes `size`, the longer one
// int(size * longer / shorter).
ImageSize shorter_side_size(int width, int height, int size);

// Pillow's resampling filters (CLIP resizes with BICUBIC, Patch-NetVLAD with BILINEAR).
enum class ResampleFilter { Bicubic, Bilinear };

// Pillow's Image.resize((width, height), filter); a copy when the size is unchanged.
Image resize(const Image& in, int width, int height, ResampleFilter filter = ResampleFilter::Bicubic);

// crop(resize(in, width, height), region), computing only the pixels inside the region (each output
// pixel depends on its own weights only, so the values are the same). The region must lie inside
// width x height.
Image resize_region(const Image& in, int width, int height, const Region& region,
                    ResampleFilter filter = ResampleFilter::Bicubic);

// resize(in, shorter_side_size(...)): torchvision 0.14's Resize(size, BICUBIC).
Image resize_shorter_side(const Image& in, int size);

// Pillow's Image.crop: the pixels of the region, with zeros (palette index 0 for P) where it
// reaches outside the image.
Image crop(const Image& in, const Region& region);

}  // namespace fmloc
