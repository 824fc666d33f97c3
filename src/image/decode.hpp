#pragma once
// JPEG and PNG decoding that gives the pixels and mode Pillow 9.4 gives (libjpeg-turbo with its
// defaults, libpng without colour transforms), so that CLIP's preprocessing can be reproduced bit
// for bit. EXIF orientation, ICC profiles, gamma and tRNS transparency are ignored, as Pillow's
// Image.open(...).convert("RGB") ignores them.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "image/image.hpp"

namespace fmloc {

// Pillow's Image.MAX_IMAGE_PIXELS: larger images are refused before any pixel memory is allocated.
inline constexpr std::uint64_t kDefaultMaxImagePixels = 89478485;

// Decodes a JPEG or PNG file (told apart by its first bytes, not its name). Throws fmloc::Error
// naming the file for anything that is not a complete, valid JPEG or PNG, or that has more than
// max_pixels.
Image decode_image_file(const std::filesystem::path& path,
                        std::uint64_t max_pixels = kDefaultMaxImagePixels);

// The same for bytes already in memory; name_for_errors starts every error message.
Image decode_image(std::span<const std::uint8_t> bytes, const std::string& name_for_errors,
                   std::uint64_t max_pixels = kDefaultMaxImagePixels);

}  // namespace fmloc
