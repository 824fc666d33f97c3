#pragma once
// The API's images (fmloc/image.hpp) as decoded Images, in the mode the same pixels would have in a
// PNG file: RGB8 and BGR8 as RGB, RGBA8 as RGBA, GRAY8 as L.
#include <cstdint>
#include <string>

#include "fmloc/image.hpp"
#include "image/image.hpp"

namespace fmloc {

// Throws fmloc::Error naming the image for a null, empty or too large view, or a stride shorter
// than a row.
Image image_from_view(const ImageView& view, const std::string& name, std::uint64_t max_pixels);
// Decodes a file or encoded bytes, or copies the pixels (decode.hpp's errors and limits).
Image decode_input(const ImageInput& input, std::uint64_t max_pixels);

}  // namespace fmloc
