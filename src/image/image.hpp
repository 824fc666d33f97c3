#pragma once
// A decoded image in the mode Pillow 9.4 gives the same file. CLIP's preprocessing resizes and
// crops in that mode and converts to RGB only at the end, so the mode decides how the pixels are
// resampled.
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace fmloc {

// L: gray. LA: gray + alpha (8-bit gray-alpha PNG). RGB. RGBA. P: palette indices (also 1-bit gray
// PNG, which Pillow resizes like P, with a black/white palette). CMYK: 4-component JPEG.
enum class ColorMode { L, LA, RGB, RGBA, P, CMYK };

inline int channels(ColorMode mode) {
  switch (mode) {
    case ColorMode::L:
    case ColorMode::P: return 1;
    case ColorMode::LA: return 2;
    case ColorMode::RGB: return 3;
    case ColorMode::RGBA:
    case ColorMode::CMYK: return 4;
  }
  return 0;
}

inline std::string_view mode_name(ColorMode mode) {  // Pillow's name for the mode
  switch (mode) {
    case ColorMode::L: return "L";
    case ColorMode::LA: return "LA";
    case ColorMode::RGB: return "RGB";
    case ColorMode::RGBA: return "RGBA";
    case ColorMode::P: return "P";
    case ColorMode::CMYK: return "CMYK";
  }
  return "?";
}

struct Image {
  int width = 0, height = 0;
  ColorMode mode = ColorMode::RGB;
  std::vector<std::uint8_t>
      pixels;  // row-major, channels() bytes per pixel; for P the palette indices
  std::vector<std::uint8_t> palette;  // P only: 256 RGB triples

  int channels() const { return fmloc::channels(mode); }
  // Whether the buffers match the size and mode.
  bool consistent() const {
    return width > 0 && height > 0 &&
           pixels.size() == std::size_t(width) * std::size_t(height) * std::size_t(channels()) &&
           (mode != ColorMode::P || palette.size() == 256 * 3);
  }
};

}  // namespace fmloc
