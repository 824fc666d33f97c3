#pragma once
// Small JPEG copies of the images a report shows, and data: URIs that embed them in the page, so
// that the page needs no other file.
#include <filesystem>
#include <string>
#include <string_view>

#include "fmloc/report.hpp"
#include "image/image.hpp"

namespace fmloc {

inline constexpr int kThumbnailJpegQuality = 85;

struct Thumbnail {
  int width = 0, height = 0;
  std::string jpeg;  // the encoded file
};

// The image in RGB (Pillow's convert("RGB") for any mode), scaled to `height` pixels high with its
// aspect kept (area averaging, so that detail does not alias), as a baseline JPEG.
Thumbnail make_thumbnail(const Image& image, int height = kThumbnailHeight);

// The same for an image file; throws fmloc::Error naming the file when it cannot be read or decoded.
Thumbnail thumbnail_of_file(const std::filesystem::path& file, int height = kThumbnailHeight);

// "data:<mime_type>;base64,<bytes in base64>" (RFC 2397, RFC 4648 without line breaks).
std::string data_uri(std::string_view mime_type, std::string_view bytes);

}  // namespace fmloc
