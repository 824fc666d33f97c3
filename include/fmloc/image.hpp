#pragma once
// Images as fmloc takes them: an image file, encoded bytes (JPEG or PNG) in memory, or pixels in
// memory that the program decoded or grabbed itself. In-memory pixels are preprocessed exactly as
// the same pixels read from a PNG file: RGB8 like an RGB PNG, GRAY8 like a grayscale PNG, RGBA8
// like an RGBA PNG (resized premultiplied, the alpha then dropped); BGR8 is RGB8 with the channels
// swapped.
//
//   cv::Mat frame = ...;  // OpenCV's BGR
//   fmloc::ImageInput input(fmloc::ImageView{frame.data, frame.cols, frame.rows, frame.step, fmloc::PixelFormat::BGR8});
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "fmloc/export.hpp"

namespace fmloc {

enum class PixelFormat { RGB8, BGR8, RGBA8, GRAY8 };

FMLOC_API int bytes_per_pixel(PixelFormat format);

// Pixels the caller owns, row by row. Nothing is copied until a call reads them.
struct FMLOC_API ImageView {
  const std::uint8_t* pixels = nullptr;
  int width = 0, height = 0;
  std::size_t stride = 0;  // bytes from the start of one row to the next; 0: width * bytes_per_pixel
  PixelFormat format = PixelFormat::RGB8;
};

// The pixels of an array as numpy lays one out: `shape` HxW (grey) or HxWxC, `strides` in bytes per
// axis (negative for a flipped view), `data` its first element. Rows may have any stride; the
// pixels of a row and their channels must be packed. Throws fmloc::Error naming the shape for a
// side of 0 or over INT_MAX, channels that are not `format`'s (an HxW array is GRAY8; RGB8 is taken
// to mean "whatever it is"), or pixels that are not packed.
FMLOC_API ImageView strided_image_view(const std::uint8_t* data, std::span<const std::int64_t> shape,
                             std::span<const std::int64_t> strides, PixelFormat format);

// One image for the CLIP engine or a Localizer: a file, encoded bytes or an ImageView. It refers
// to the caller's bytes or pixels, which must stay alive while a call uses it. Its name is what
// results and error messages call it, and how score matrices (LocalizerOptions::local_scores) and
// the synthetic world's simulated sensor find a frame.
class FMLOC_API ImageInput {
 public:
  enum class Kind { File, Encoded, Pixels };

  ImageInput(const std::filesystem::path& file, std::string name = {});  // name: the file's name by default
  ImageInput(const char* file) : ImageInput(std::filesystem::path(file)) {}
  ImageInput(const std::string& file) : ImageInput(std::filesystem::path(file)) {}
  ImageInput(const ImageView& pixels, std::string name = "frame");
  // A JPEG or PNG file's bytes (told apart by their first bytes).
  static ImageInput encoded(std::span<const std::uint8_t> bytes, std::string name = "frame");

  Kind kind() const { return kind_; }
  const std::string& name() const { return name_; }
  const std::filesystem::path& file() const { return file_; }        // Kind::File
  std::span<const std::uint8_t> bytes() const { return bytes_; }    // Kind::Encoded
  const ImageView& pixels() const { return pixels_; }                // Kind::Pixels

 private:
  ImageInput() = default;
  Kind kind_ = Kind::File;
  std::string name_;
  std::filesystem::path file_;
  std::span<const std::uint8_t> bytes_;
  ImageView pixels_;
};

// Image normalisation (after the resize of the shorter side to image_size and the centre crop).
// The defaults are openai/CLIP's constants, rounded to float32 as torch does it (decimal to double,
// then to float), as values read from a config file are.
struct FMLOC_API ImageNormalization {
  std::array<float, 3> mean{static_cast<float>(0.48145466), static_cast<float>(0.4578275),
                            static_cast<float>(0.40821073)};
  std::array<float, 3> std{static_cast<float>(0.26862954), static_cast<float>(0.26130258),
                           static_cast<float>(0.27577711)};
};

}  // namespace fmloc
