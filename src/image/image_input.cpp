// fmloc/image.hpp: images as the API takes them, and their decoding into an Image.
#include "image/image_input.hpp"

#include <fmt/format.h>

#include <fmt/ranges.h>

#include <algorithm>
#include <climits>

#include "fmloc/core.hpp"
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

namespace {

std::string_view format_name(PixelFormat format) {
  switch (format) {
    case PixelFormat::RGB8: return "RGB";
    case PixelFormat::BGR8: return "BGR";
    case PixelFormat::RGBA8: return "RGBA";
    case PixelFormat::GRAY8: return "GRAY";
  }
  return "?";
}

}  // namespace

ImageView strided_image_view(const std::uint8_t* data, std::span<const std::int64_t> shape,
                             std::span<const std::int64_t> strides, PixelFormat format) {
  const std::string shape_text = fmt::format("{}", fmt::join(shape, "x"));
  if ((shape.size() != 2 && shape.size() != 3) || strides.size() != shape.size())
    throw Error(fmt::format("an image array must be HxW or HxWxC, not of shape {}", shape_text));
  const bool grey = shape.size() == 2;
  const std::int64_t channels = grey ? 1 : shape[2];
  const int expected = bytes_per_pixel(format);
  if (grey ? format != PixelFormat::GRAY8 && format != PixelFormat::RGB8 : channels != expected)
    throw Error(fmt::format("an image array of shape {} does not hold {}-channel pixels (format {}); pass the "
                            "format its channels are in: RGB or BGR (3), RGBA (4), GRAY (1 or HxW)",
                            shape_text, expected, format_name(format)));
  const std::int64_t height = shape[0], width = shape[1];
  if (height < 1 || width < 1) throw Error(fmt::format("an image array of shape {} has no pixels", shape_text));
  // ImageView's sides are ints: a larger side (a sparse memmap) would wrap around.
  if (height > INT_MAX || width > INT_MAX)
    throw Error(fmt::format("an image array of shape {} has {} pixels, more than max_image_pixels allows (and "
                            "sides of at most {} pixels)",
                            shape_text, static_cast<std::uint64_t>(height) * static_cast<std::uint64_t>(width), INT_MAX));
  // Packed pixels and channels; a row at least as long as its pixels (width * channels fits: both
  // are at most INT_MAX and channels at most 4).
  const bool channels_packed = grey || strides[2] == 1;
  if (strides[1] != channels || !channels_packed || strides[0] < width * channels)
    throw Error(fmt::format("an image array of shape {} is not contiguous along its rows; pass "
                            "numpy.ascontiguousarray(image)",
                            shape_text));
  return {data, static_cast<int>(width), static_cast<int>(height), static_cast<std::size_t>(strides[0]),
          grey ? PixelFormat::GRAY8 : format};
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
