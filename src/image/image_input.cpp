// fmloc/image.hpp: images as the API takes them, and their decoding into an Image.
#include "image/image_input.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "fmloc/error.hpp"
#include "image/decode.hpp"

namespace fmloc {

int bytes_per_pixel(PixelFormat format) {
  switch (format) {
    case PixelFormat::RGB8:
    case PixelFormat::BGR8: return 3;
    case PixelFormat::RGBA8: return 4;
    case PixelFormat::GRAY8: return 1;
  }
  throw Error("ImageView::format: not a PixelFormat");
}

ImageInput::ImageInput(const std::filesystem::path& file, std::string name)
    : kind_(Kind::File), name_(name.empty() ? file.filename().string() : std::move(name)), file_(file) {}

ImageInput::ImageInput(const ImageView& pixels, std::string name)
    : kind_(Kind::Pixels), name_(std::move(name)), pixels_(pixels) {}

ImageInput ImageInput::encoded(std::span<const std::uint8_t> bytes, std::string name) {
  ImageInput input;
  input.kind_ = Kind::Encoded;
  input.name_ = std::move(name);
  input.bytes_ = bytes;
  return input;
}

Image image_from_view(const ImageView& view, const std::string& name, std::uint64_t max_pixels) {
  const auto fail = [&](const std::string& why) { return Error(fmt::format("{}: {}", name, why)); };
  const int bpp = bytes_per_pixel(view.format);
  if (!view.pixels) throw fail("ImageView::pixels is null");
  if (view.width < 1 || view.height < 1)
    throw fail(fmt::format("ImageView is {}x{}, it needs at least one pixel", view.width, view.height));
  const std::uint64_t pixels = static_cast<std::uint64_t>(view.width) * static_cast<std::uint64_t>(view.height);
  if (pixels > max_pixels)
    throw fail(fmt::format("image is {}x{} = {} pixels, more than the limit of {}", view.width, view.height, pixels,
                           max_pixels));
  const std::size_t row_bytes = static_cast<std::size_t>(view.width) * bpp;
  const std::size_t stride = view.stride == 0 ? row_bytes : view.stride;
  if (stride < row_bytes)
    throw fail(fmt::format("ImageView::stride {} is less than a row of {} bytes", view.stride, row_bytes));
  Image image;
  image.width = view.width;
  image.height = view.height;
  image.mode = view.format == PixelFormat::GRAY8 ? ColorMode::L
               : view.format == PixelFormat::RGBA8 ? ColorMode::RGBA
                                                   : ColorMode::RGB;
  image.pixels.resize(static_cast<std::size_t>(pixels) * bpp);
  for (int y = 0; y < view.height; ++y) {
    const std::uint8_t* src = view.pixels + static_cast<std::size_t>(y) * stride;
    std::uint8_t* dst = image.pixels.data() + static_cast<std::size_t>(y) * row_bytes;
    if (view.format == PixelFormat::BGR8) {
      for (int x = 0; x < view.width; ++x) {
        dst[3 * x] = src[3 * x + 2];
        dst[3 * x + 1] = src[3 * x + 1];
        dst[3 * x + 2] = src[3 * x];
      }
    } else {
      std::copy_n(src, row_bytes, dst);
    }
  }
  return image;
}

Image decode_input(const ImageInput& input, std::uint64_t max_pixels) {
  switch (input.kind()) {
    case ImageInput::Kind::File: return decode_image_file(input.file(), max_pixels);
    case ImageInput::Kind::Encoded: return decode_image(input.bytes(), input.name(), max_pixels);
    case ImageInput::Kind::Pixels: return image_from_view(input.pixels(), input.name(), max_pixels);
  }
  throw Error(input.name() + ": not an image input");
}

}  // namespace fmloc
