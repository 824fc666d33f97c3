#include "image/preprocess.hpp"

#include <algorithm>
#include <cstddef>
#include <stdexcept>

#include "image/resize.hpp"

namespace fmloc {
namespace {

// torchvision's crop offset int(round((side - size) / 2.0)) for side >= size: Python's round takes
// halves to the even neighbour.
int crop_offset(int side, int size) {
  const int d = side - size, half = d / 2;
  return d % 2 == 1 && half % 2 == 1 ? half + 1 : half;
}

}  // namespace

Image center_crop(const Image& in, int size) {
  if (size <= 0) throw std::invalid_argument("center_crop: size must be positive");
  const int pad_left = std::max(size - in.width, 0) / 2;
  const int pad_top = std::max(size - in.height, 0) / 2;
  const int left = crop_offset(std::max(in.width, size), size) - pad_left;
  const int top = crop_offset(std::max(in.height, size), size) - pad_top;
  return crop(in, {left, top, size, size});  // crop fills what lies outside with zeros
}

Image to_rgb(const Image& in) {
  if (!in.consistent()) throw std::invalid_argument("to_rgb: inconsistent image buffers");
  if (in.mode == ColorMode::RGB) return in;
  Image out;
  out.width = in.width;
  out.height = in.height;
  out.mode = ColorMode::RGB;
  const std::size_t n = std::size_t(in.width) * in.height;
  out.pixels.resize(n * 3);
  const std::uint8_t* src = in.pixels.data();
  std::uint8_t* dst = out.pixels.data();
  switch (in.mode) {
    case ColorMode::L:
    case ColorMode::LA: {
      const int step = in.channels();
      for (std::size_t i = 0; i < n; ++i) std::fill_n(dst + 3 * i, 3, src[i * step]);
      break;
    }
    case ColorMode::RGBA:
      for (std::size_t i = 0; i < n; ++i) std::copy_n(src + 4 * i, 3, dst + 3 * i);
      break;
    case ColorMode::P:
      for (std::size_t i = 0; i < n; ++i) std::copy_n(&in.palette[3 * src[i]], 3, dst + 3 * i);
      break;
    case ColorMode::CMYK:
      // Pillow's cmyk2rgb: c' = nk - c * nk / 255 (MULDIV255 rounding), nk = 255 - k.
      for (std::size_t i = 0; i < n; ++i) {
        const int nk = 255 - src[4 * i + 3];
        for (int c = 0; c < 3; ++c) {
          const int t = src[4 * i + c] * nk + 128;
          dst[3 * i + c] =
              static_cast<std::uint8_t>(std::clamp(nk - ((t + (t >> 8)) >> 8), 0, 255));
        }
      }
      break;
    case ColorMode::RGB: break;
  }
  return out;
}

void preprocess_image(const Image& decoded, const PreprocessSpec& spec, float* chw_out) {
  const int n = spec.size;
  const ImageSize resized = shorter_side_size(decoded.width, decoded.height, n);
  // The resized image is never smaller than the crop, so there is no padding, and only the cropped
  // pixels need computing.
  const Region box{crop_offset(resized.width, n), crop_offset(resized.height, n), n, n};
  const Image rgb = to_rgb(resize_region(decoded, resized.width, resized.height, box));

  // ToTensor (x / 255.0f) then Normalize ((x - mean) / std) for every byte value, with the same
  // float32 operations, so the table gives the same bits.
  float table[3][256];
  for (int c = 0; c < 3; ++c)
    for (int v = 0; v < 256; ++v)
      table[c][v] = (static_cast<float>(v) / 255.0f - spec.normalization.mean[c]) / spec.normalization.std[c];
  const std::size_t plane = std::size_t(n) * n;
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c) chw_out[c * plane + i] = table[c][rgb.pixels[3 * i + c]];
}

}  // namespace fmloc
