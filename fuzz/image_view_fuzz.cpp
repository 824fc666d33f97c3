// The array adapter's size arithmetic (strided_image_view, what the Python binding takes numpy
// arrays through): any shape, strides and format, as a hostile or sparse array could give them.
// An accepted view must be one whose rows and pixels lie where the shape and strides say, with
// int sides; when it fits the input's bytes, it is decoded and preprocessed as a frame would be.
#include <cstring>
#include <vector>

#include "fmloc/image.hpp"
#include "fuzz_support.hpp"
#include "image/image_input.hpp"
#include "image/preprocess.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  // 1 byte: dimensions (2 or 3) and format; then 8 bytes per side and per stride; the rest: pixels.
  if (size < 1) return 0;
  const std::size_t dims = 2 + (data[0] & 1);
  const PixelFormat format = static_cast<PixelFormat>((data[0] >> 1) % 4);
  if (size < 1 + 16 * dims) return 0;
  std::vector<std::int64_t> shape(dims), strides(dims);
  std::memcpy(shape.data(), data + 1, 8 * dims);
  std::memcpy(strides.data(), data + 1 + 8 * dims, 8 * dims);
  const std::uint8_t* pixels = data + 1 + 16 * dims;
  const std::size_t bytes = size - 1 - 16 * dims;
  return fuzz::run([&] {
    const ImageView view = strided_image_view(pixels, shape, strides, format);
    FUZZ_CHECK(view.width >= 1 && view.height >= 1);
    FUZZ_CHECK(view.width == shape[1] && view.height == shape[0]);
    const std::size_t row = static_cast<std::size_t>(view.width) * bytes_per_pixel(view.format);
    FUZZ_CHECK(view.stride >= row);
    FUZZ_CHECK(static_cast<std::int64_t>(view.stride) == strides[0]);
    // The rows the view spans, in 128 bits: a huge stride must not wrap into a small extent.
    const unsigned __int128 extent = static_cast<unsigned __int128>(view.height - 1) * view.stride + row;
    if (extent > bytes) return;
    const Image image = image_from_view(view, "array", 1 << 20);
    FUZZ_CHECK(image.consistent());
    const PreprocessSpec spec{.size = 32};
    std::vector<float> chw(3 * spec.size * spec.size);
    preprocess_image(image, spec, chw.data());
  });
}
