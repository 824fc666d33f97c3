#include "image/decode.hpp"

#include <fmt/format.h>
// clang-format off
#include <cstdio>  // jpeglib.h needs FILE and size_t first
#include <jpeglib.h>
#include <jerror.h>
// clang-format on
#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstring>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

bool starts_with(std::span<const std::uint8_t> bytes, std::span<const std::uint8_t> magic) {
  return bytes.size() >= magic.size() && std::equal(magic.begin(), magic.end(), bytes.begin());
}

constexpr std::uint8_t kJpegMagic[] = {0xFF, 0xD8, 0xFF};
constexpr std::uint8_t kPngMagic[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};

// Called with the size from the header, before the pixel buffer exists.
void check_pixel_limit(const std::string& name, std::uint64_t width, std::uint64_t height,
                       std::uint64_t max_pixels) {
  if (width * height > max_pixels)
    throw Error(fmt::format("{}: image is {}x{} = {} pixels, more than the limit of {}", name,
                            width, height, width * height, max_pixels));
}

// ---- JPEG --------------------------------------------------------------------------------------
//
// libjpeg reports a fatal error through error_exit, which must not return. It jumps back to the
// setjmp in one of the *_guarded functions below; those hold no C++ objects, so the jump skips no
// destructor, and their caller turns the saved message into an fmloc::Error.

struct JpegErrorManager {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool truncated;
};

// Each scan of a progressive JPEG is a pass over the whole image, and libjpeg (Debian 12's
// libjpeg-turbo 2.1.5) has no limit on their number: a 726 kB file of 20,000 repeated scans of a
// 4096 x 4096 image took 141 s. Real files have a dozen or two. So the scans are limited to 256,
// and to 2^30 pixels decoded over all scans (64 scans of a 16-megapixel image), at least 32.
constexpr int kMaxJpegScans = 256, kMinJpegScanLimit = 32;
constexpr std::uint64_t kMaxJpegScanPixels = std::uint64_t(1) << 30;

int jpeg_scan_limit(const jpeg_decompress_struct& d) {
  const std::uint64_t pixels = std::max<std::uint64_t>(1, std::uint64_t(d.image_width) * d.image_height);
  return static_cast<int>(std::clamp<std::uint64_t>(kMaxJpegScanPixels / pixels, kMinJpegScanLimit, kMaxJpegScans));
}
// libjpeg's working memory (a progressive image keeps all its coefficients): enough for the
// largest image the pixel limit lets through.
constexpr long kJpegMemoryLimit = 1L << 30;

void jpeg_count_scans(j_common_ptr cinfo) {
  const auto* d = reinterpret_cast<j_decompress_ptr>(cinfo);
  if (const int limit = jpeg_scan_limit(*d); d->input_scan_number > limit) {
    auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
    std::snprintf(err->message, sizeof err->message,
                  "more than %d scans (a progressive JPEG that costly to decode is refused)", limit);
    std::longjmp(err->jump, 1);
  }
}

void jpeg_fail(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

// Pillow silences libjpeg's warnings (data it can recover from) except running out of data, which
// it reports as "image file is truncated"; jpeg_mem_src warns JWRN_JPEG_EOF at exactly that point.
void jpeg_message(j_common_ptr cinfo, int level) {
  if (level < 0 && cinfo->err->msg_code == JWRN_JPEG_EOF) {
    auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
    err->truncated = true;
    std::longjmp(err->jump, 1);
  }
}

struct JpegDecoder {
  jpeg_decompress_struct cinfo{};  // zeroed, so that destroying it before creation is a no-op
  JpegErrorManager err{};
  jpeg_progress_mgr progress{};

  JpegDecoder() {
    cinfo.err = jpeg_std_error(&err.pub);
    err.pub.error_exit = jpeg_fail;
    err.pub.emit_message = jpeg_message;
    progress.progress_monitor = jpeg_count_scans;
  }
  ~JpegDecoder() { jpeg_destroy_decompress(&cinfo); }
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;
};

bool jpeg_read_header_guarded(JpegDecoder& d, std::span<const std::uint8_t> bytes) {
  if (setjmp(d.err.jump)) return false;
  jpeg_create_decompress(&d.cinfo);
  d.cinfo.progress = &d.progress;
  d.cinfo.mem->max_memory_to_use = kJpegMemoryLimit;
  jpeg_mem_src(&d.cinfo, bytes.data(), bytes.size());
  jpeg_read_header(&d.cinfo, TRUE);
  return true;
}

bool jpeg_read_pixels_guarded(JpegDecoder& d, J_COLOR_SPACE out_color_space, std::uint8_t* pixels,
                              std::size_t row_bytes) {
  if (setjmp(d.err.jump)) return false;
  // Everything else stays at libjpeg's defaults, as in Pillow: JDCT_ISLOW, fancy upsampling.
  d.cinfo.out_color_space = out_color_space;
  jpeg_start_decompress(&d.cinfo);
  while (d.cinfo.output_scanline < d.cinfo.output_height) {
    JSAMPROW row = pixels + d.cinfo.output_scanline * row_bytes;
    jpeg_read_scanlines(&d.cinfo, &row, 1);
  }
  jpeg_finish_decompress(&d.cinfo);
  return true;
}

[[noreturn]] void throw_jpeg_error(const JpegDecoder& d, const std::string& name) {
  if (d.err.truncated) throw Error(name + ": truncated JPEG data");
  throw Error(name + ": invalid JPEG data: " + d.err.message);
}

Image decode_jpeg(std::span<const std::uint8_t> bytes, const std::string& name,
                  std::uint64_t max_pixels) {
  JpegDecoder d;
  if (!jpeg_read_header_guarded(d, bytes)) throw_jpeg_error(d, name);
  check_pixel_limit(name, d.cinfo.image_width, d.cinfo.image_height, max_pixels);

  Image image;
  J_COLOR_SPACE out_color_space;
  // Pillow picks the mode from the component count alone and leaves the colour transform to
  // libjpeg.
  switch (d.cinfo.num_components) {
    case 1:
      image.mode = ColorMode::L;
      out_color_space = JCS_GRAYSCALE;
      break;
    case 3:
      image.mode = ColorMode::RGB;
      out_color_space = JCS_RGB;
      break;
    case 4:
      image.mode = ColorMode::CMYK;
      out_color_space = JCS_CMYK;
      break;
    default:
      throw Error(
          fmt::format("{}: cannot handle a JPEG with {} components", name, d.cinfo.num_components));
  }
  image.width = static_cast<int>(d.cinfo.image_width);
  image.height = static_cast<int>(d.cinfo.image_height);
  const std::size_t row_bytes = std::size_t(image.width) * image.channels();
  image.pixels.resize(row_bytes * image.height);
  if (!jpeg_read_pixels_guarded(d, out_color_space, image.pixels.data(), row_bytes))
    throw_jpeg_error(d, name);
  // Pillow reads 4-component JPEGs as "CMYK;I": it assumes Adobe's inverted CMYK and inverts it.
  if (image.mode == ColorMode::CMYK)
    for (auto& v : image.pixels) v = static_cast<std::uint8_t>(255 - v);
  return image;
}

// ---- PNG ---------------------------------------------------------------------------------------
//
// libpng errors end the same way: png_fail saves the message and jumps to png_jmpbuf, set in the
// *_guarded functions, which hold no C++ objects.

struct PngDecoder {
  png_structp png = nullptr;
  png_infop info = nullptr;
  std::span<const std::uint8_t> bytes;
  std::size_t offset = 0;
  bool truncated = false;
  char message[256] = {};

  ~PngDecoder() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

void png_fail(png_structp png, png_const_charp message) {
  auto* d = static_cast<PngDecoder*>(png_get_error_ptr(png));
  std::snprintf(d->message, sizeof d->message, "%s", message);
  png_longjmp(png, 1);
}

void png_ignore_warning(png_structp, png_const_charp) {}

void png_read_bytes(png_structp png, png_bytep out, std::size_t n) {
  auto* d = static_cast<PngDecoder*>(png_get_io_ptr(png));
  if (n > d->bytes.size() - d->offset) {
    d->truncated = true;
    png_error(png, "truncated");
  }
  std::memcpy(out, d->bytes.data() + d->offset, n);
  d->offset += n;
}

bool png_read_header_guarded(PngDecoder& d) {
  if (setjmp(png_jmpbuf(d.png))) return false;
  png_set_read_fn(d.png, &d, png_read_bytes);
  // Pillow rejects a bad checksum in any chunk before the image data, ancillary ones included.
  png_set_crc_action(d.png, PNG_CRC_DEFAULT, PNG_CRC_ERROR_QUIT);
  png_read_info(d.png, d.info);
  return true;
}

[[noreturn]] void throw_png_error(const PngDecoder& d, const std::string& name) {
  if (d.truncated) throw Error(name + ": truncated PNG data");
  throw Error(name + ": invalid PNG data: " + d.message);
}

// Pillow's mode for a PNG type (PngImagePlugin._MODES), all read as 8 bits per sample.
ColorMode png_mode(int color_type, int bit_depth, const std::string& name) {
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY:
      if (bit_depth == 16)
        throw Error(name +
                    ": 16-bit grayscale PNG is not supported (Pillow's mode I, which CLIP's "
                    "preprocessing clips at 255)");
      return bit_depth == 1 ? ColorMode::P : ColorMode::L;  // "1" is resized like P
    case PNG_COLOR_TYPE_GRAY_ALPHA:
      return bit_depth == 8 ? ColorMode::LA : ColorMode::RGBA;  // Pillow opens 16-bit LA as RGBA
    case PNG_COLOR_TYPE_RGB: return ColorMode::RGB;
    case PNG_COLOR_TYPE_RGB_ALPHA: return ColorMode::RGBA;
    case PNG_COLOR_TYPE_PALETTE: return ColorMode::P;
  }
  throw Error(fmt::format("{}: invalid PNG data: colour type {}", name, color_type));
}

// Sets libpng's transforms for png_mode's 8-bit layout (row_bytes per row) and reads the image.
bool png_read_pixels_guarded(PngDecoder& d, std::size_t row_bytes, png_bytepp rows) {
  if (setjmp(png_jmpbuf(d.png))) return false;
  const int color_type = png_get_color_type(d.png, d.info);
  const int bit_depth = png_get_bit_depth(d.png, d.info);
  if (bit_depth == 16) png_set_strip_16(d.png);  // Pillow's ";16B" raw modes keep the high byte
  if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA && bit_depth == 16) png_set_gray_to_rgb(d.png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth > 1 && bit_depth < 8)
    png_set_expand_gray_1_2_4_to_8(d.png);  // scales to 0..255, as Pillow's L;2 and L;4 do
  else if (bit_depth < 8)
    png_set_packing(d.png);  // palette indices, and 1-bit gray as indices 0 and 1
  png_set_interlace_handling(d.png);
  png_read_update_info(d.png, d.info);
  if (png_get_rowbytes(d.png, d.info) != row_bytes) png_error(d.png, "unexpected row layout");
  png_set_crc_action(d.png, PNG_CRC_QUIET_USE, PNG_CRC_QUIET_USE);  // Pillow skips IDAT checksums
  png_read_image(d.png, rows);
  // No png_read_end: Pillow does not need the chunks after the image data either.
  return true;
}

// Pillow's palette: the PLTE entries, then its default gray ramp (i, i, i) for the unused indices.
std::vector<std::uint8_t> png_palette(png_structp png, png_infop info, int color_type) {
  std::vector<std::uint8_t> palette(256 * 3);
  for (int i = 0; i < 256; ++i)
    std::fill_n(palette.begin() + 3 * i, 3, static_cast<std::uint8_t>(i));
  if (color_type == PNG_COLOR_TYPE_GRAY) {  // 1-bit gray: mode "1" has pixels 0 and 255
    std::fill_n(palette.begin() + 3, 3, 255);
    return palette;
  }
  png_colorp entries = nullptr;
  int count = 0;
  png_get_PLTE(png, info, &entries, &count);
  for (int i = 0; i < count; ++i) {
    palette[3 * i] = entries[i].red;
    palette[3 * i + 1] = entries[i].green;
    palette[3 * i + 2] = entries[i].blue;
  }
  return palette;
}

Image decode_png(std::span<const std::uint8_t> bytes, const std::string& name,
                 std::uint64_t max_pixels) {
  PngDecoder d;
  d.bytes = bytes;
  d.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &d, png_fail, png_ignore_warning);
  if (d.png) d.info = png_create_info_struct(d.png);
  if (!d.info) throw Error(name + ": out of memory for the PNG decoder");
  if (!png_read_header_guarded(d)) throw_png_error(d, name);
  const std::uint64_t width = png_get_image_width(d.png, d.info);
  const std::uint64_t height = png_get_image_height(d.png, d.info);
  check_pixel_limit(name, width, height, max_pixels);

  const int color_type = png_get_color_type(d.png, d.info);
  Image image;
  image.mode = png_mode(color_type, png_get_bit_depth(d.png, d.info), name);
  if (image.mode == ColorMode::P) image.palette = png_palette(d.png, d.info, color_type);
  image.width = static_cast<int>(width);
  image.height = static_cast<int>(height);
  const std::size_t row_bytes = width * image.channels();
  image.pixels.resize(row_bytes * height);
  std::vector<png_bytep> rows(height);
  for (std::size_t y = 0; y < height; ++y) rows[y] = image.pixels.data() + y * row_bytes;
  if (!png_read_pixels_guarded(d, row_bytes, rows.data())) throw_png_error(d, name);
  return image;
}

}  // namespace

Image decode_image(std::span<const std::uint8_t> bytes, const std::string& name_for_errors,
                   std::uint64_t max_pixels) {
  if (starts_with(bytes, kJpegMagic)) return decode_jpeg(bytes, name_for_errors, max_pixels);
  if (starts_with(bytes, kPngMagic)) return decode_png(bytes, name_for_errors, max_pixels);
  if (bytes.empty()) throw Error(name_for_errors + ": empty file, not a JPEG or PNG image");
  throw Error(name_for_errors + ": not a JPEG or PNG image");
}

Image decode_image_file(const std::filesystem::path& path, std::uint64_t max_pixels) {
  const std::string bytes = read_file(path);
  return decode_image({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()},
                      path.string(), max_pixels);
}

}  // namespace fmloc
