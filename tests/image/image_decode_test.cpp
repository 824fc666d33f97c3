#include "image/decode.hpp"

#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>
// clang-format off
#include <cstdio>  // jpeglib.h needs FILE and size_t first
#include <jpeglib.h>
// clang-format on

#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "image/preprocess.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::TempDir;

std::filesystem::path reference_image(const std::string& name) {
  return test::clip_testdata() / "images" / name;
}

// The message of the fmloc::Error that decoding the file throws; checks it is one line naming it.
std::string decode_error(const std::filesystem::path& path,
                         std::uint64_t max_pixels = kDefaultMaxImagePixels) {
  try {
    decode_image_file(path, max_pixels);
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    return message;
  }
  ADD_FAILURE() << "no error for " << path;
  return {};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A PNG written by libpng: one sample per value, row by row (16-bit samples as numbers up to
// 65535).
struct PngSpec {
  int width, height, color_type, bit_depth;
  std::vector<int> samples;
  bool interlaced = false;
  std::vector<png_color> palette = {};
  std::vector<png_byte> palette_alpha = {};  // a tRNS chunk for palette images
  int transparent_gray = -1;                 // a tRNS chunk for gray images
};

void write_png(const std::filesystem::path& path, const PngSpec& spec) {
  const int samples_per_pixel = static_cast<int>(spec.samples.size()) / (spec.width * spec.height);
  const int bytes_per_sample = spec.bit_depth == 16 ? 2 : 1;
  std::vector<png_byte> bytes;
  for (int v : spec.samples) {
    if (bytes_per_sample == 2) bytes.push_back(static_cast<png_byte>(v >> 8));
    bytes.push_back(static_cast<png_byte>(v));
  }
  std::vector<png_bytep> rows(spec.height);
  for (int y = 0; y < spec.height; ++y)
    rows[y] = &bytes[std::size_t(y) * spec.width * samples_per_pixel * bytes_per_sample];

  FILE* file = std::fopen(path.c_str(), "wb");
  ASSERT_NE(file, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(file);
    FAIL() << "libpng could not write " << path;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, spec.width, spec.height, spec.bit_depth, spec.color_type,
               spec.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!spec.palette.empty())
    png_set_PLTE(png, info, spec.palette.data(), static_cast<int>(spec.palette.size()));
  if (!spec.palette_alpha.empty())
    png_set_tRNS(png, info, spec.palette_alpha.data(), static_cast<int>(spec.palette_alpha.size()),
                 nullptr);
  if (spec.transparent_gray >= 0) {
    png_color_16 gray{};
    gray.gray = static_cast<png_uint_16>(spec.transparent_gray);
    png_set_tRNS(png, info, nullptr, 0, &gray);
  }
  png_write_info(png, info);
  if (spec.bit_depth < 8) png_set_packing(png);
  png_write_image(png, rows.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  std::fclose(file);
}

Image write_and_decode(const PngSpec& spec) {
  TempDir dir;
  write_png(dir / "x.png", spec);
  return decode_image_file(dir / "x.png");
}

std::vector<std::uint8_t> bytes_of(std::initializer_list<int> values) {
  return std::vector<std::uint8_t>(values.begin(), values.end());
}

std::string png_chunk(const std::string& type, const std::string& data) {
  std::string out(4, '\0');
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>(data.size() >> (24 - 8 * i));
  out += type + data;
  uLong crc = crc32(0, reinterpret_cast<const Bytef*>(out.data() + 4), out.size() - 4);
  for (int i = 0; i < 4; ++i) out += static_cast<char>(crc >> (24 - 8 * i));
  return out;
}

std::string big_endian32(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}

// ---- errors ------------------------------------------------------------------------------------

TEST(ImageDecode, EmptyFileIsAnError) {
  TempDir dir;
  test::write_bytes(dir / "empty.jpg", "");
  EXPECT_TRUE(contains(decode_error(dir / "empty.jpg"), "not a JPEG or PNG image"));
}

TEST(ImageDecode, TextFileIsAnError) {
  TempDir dir;
  test::write_bytes(dir / "notes.png", "these are not the pixels you are looking for\n");
  EXPECT_TRUE(contains(decode_error(dir / "notes.png"), "not a JPEG or PNG image"));
}

TEST(ImageDecode, MissingFileIsAnError) {
  TempDir dir;
  decode_error(dir / "missing.jpg");
}

TEST(ImageDecode, TruncatedJpegIsAnError) {
  TempDir dir;
  for (const char* name : {"vpr_q1.jpg", "pillow_dogs_progressive.jpg", "pillow_hopper_gray.jpg"}) {
    const std::string bytes = read_file(reference_image(name));
    // Half the file, and the whole file but its end-of-image marker: Pillow calls both truncated.
    for (std::size_t size : {bytes.size() / 2, bytes.size() - 2}) {
      SCOPED_TRACE(std::string(name) + " cut to " + std::to_string(size) + " bytes");
      test::write_bytes(dir / name, bytes.substr(0, size));
      EXPECT_TRUE(contains(decode_error(dir / name), "truncated JPEG data"));
    }
  }
}

TEST(ImageDecode, CorruptJpegIsAnError) {
  TempDir dir;
  // A frame header whose length does not match its 3 components.
  const std::string bytes("\xFF\xD8\xFF\xC0\x00\x0B\x08\x00\x01\x00\x01\x03", 12);
  test::write_bytes(dir / "corrupt.jpg", bytes + std::string(100, '\x01'));
  const std::string message = decode_error(dir / "corrupt.jpg");
  EXPECT_TRUE(contains(message, "invalid JPEG data: Bogus marker length")) << message;
}

TEST(ImageDecode, TruncatedPngIsAnError) {
  TempDir dir;
  for (const char* name : {"pillow_transparent_rgba.png", "pillow_hopper_palette.png"}) {
    const std::string bytes = read_file(reference_image(name));
    for (std::size_t size : {std::size_t(20), bytes.size() / 2}) {
      SCOPED_TRACE(std::string(name) + " cut to " + std::to_string(size) + " bytes");
      test::write_bytes(dir / name, bytes.substr(0, size));
      EXPECT_TRUE(contains(decode_error(dir / name), "truncated PNG data"));
    }
  }
}

TEST(ImageDecode, CorruptPngIsAnError) {
  TempDir dir;
  std::string bytes = read_file(reference_image("derived_crop_235x224.png"));
  bytes[20] ^= 1;  // inside IHDR: its checksum no longer matches, which Pillow refuses too
  test::write_bytes(dir / "corrupt.png", bytes);
  EXPECT_TRUE(contains(decode_error(dir / "corrupt.png"), "invalid PNG data"));
}

TEST(ImageDecode, RefusesImagesOverThePixelLimit) {
  const std::string message = decode_error(reference_image("pillow_hopper.jpg"), 16383);
  EXPECT_TRUE(contains(message, "128x128")) << message;
  EXPECT_TRUE(contains(message, "16384")) << message;
  EXPECT_TRUE(contains(message, "16383")) << message;
  EXPECT_TRUE(contains(decode_error(reference_image("pillow_hopper_palette.png"), 100), "100"));
  EXPECT_EQ(decode_image_file(reference_image("pillow_hopper.jpg"), 16384).width, 128);
  EXPECT_EQ(kDefaultMaxImagePixels, 89478485u);  // Pillow's Image.MAX_IMAGE_PIXELS
}

// Headers that declare a huge image over a few bytes of data: refused from the header alone, so
// nothing of that size is ever allocated (it would need 30 GB).
TEST(ImageDecode, RefusesHugePngFromItsHeader) {
  TempDir dir;
  const std::string ihdr =
      big_endian32(100000) + big_endian32(100000) + "\x08\x02" + std::string(3, '\0');  // 8-bit RGB
  test::write_bytes(dir / "huge.png", "\x89PNG\r\n\x1a\n" + png_chunk("IHDR", ihdr) +
                                          png_chunk("IDAT", std::string(16, '\0')) +
                                          png_chunk("IEND", ""));
  const std::string message = decode_error(dir / "huge.png");
  EXPECT_TRUE(contains(message, "100000x100000")) << message;
  EXPECT_TRUE(contains(message, "89478485")) << message;
}

TEST(ImageDecode, RefusesHugeJpegFromItsHeader) {
  TempDir dir;
  std::string bytes = read_file(reference_image("pillow_hopper.jpg"));
  const std::size_t sof = bytes.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  bytes.replace(sof + 5, 4, "\xFD\xE8\xFD\xE8");  // height and width 65000
  test::write_bytes(dir / "huge.jpg", bytes);
  const std::string message = decode_error(dir / "huge.jpg");
  EXPECT_TRUE(contains(message, "65000x65000")) << message;
}

// ---- formats and modes -------------------------------------------------------------------------

TEST(ImageDecode, TellsFormatsByContentNotName) {
  TempDir dir;
  test::write_bytes(dir / "photo.png", read_file(reference_image("pillow_hopper.jpg")));
  test::write_bytes(dir / "drawing.jpg", read_file(reference_image("pillow_transparent_rgba.png")));
  EXPECT_EQ(decode_image_file(dir / "photo.png").mode, ColorMode::RGB);
  EXPECT_EQ(decode_image_file(dir / "drawing.jpg").mode, ColorMode::RGBA);
  const std::string bytes = read_file(reference_image("pillow_hopper_gray.jpg"));
  const Image gray = decode_image(
      {reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()}, "memory", 1 << 20);
  EXPECT_EQ(gray.mode, ColorMode::L);
  EXPECT_EQ(gray.pixels.size(), 128u * 128u);
}

TEST(ImageDecode, GrayPngStaysL) {
  const Image l = write_and_decode({3, 2, PNG_COLOR_TYPE_GRAY, 8, {0, 1, 2, 100, 200, 255}});
  EXPECT_EQ(l.mode, ColorMode::L);
  EXPECT_EQ(l.pixels, bytes_of({0, 1, 2, 100, 200, 255}));
  // A transparent gray value changes nothing: convert("RGB") ignores it.
  PngSpec with_trns{3, 2, PNG_COLOR_TYPE_GRAY, 8, {0, 1, 2, 100, 200, 255}};
  with_trns.transparent_gray = 100;
  EXPECT_EQ(write_and_decode(with_trns).pixels, l.pixels);
  // 2- and 4-bit gray are scaled to 0..255 (Pillow's L;2 and L;4).
  const Image l2 = write_and_decode({4, 1, PNG_COLOR_TYPE_GRAY, 2, {0, 1, 2, 3}});
  EXPECT_EQ(l2.mode, ColorMode::L);
  EXPECT_EQ(l2.pixels, bytes_of({0, 85, 170, 255}));
  const Image l4 = write_and_decode({3, 1, PNG_COLOR_TYPE_GRAY, 4, {0, 7, 15}});
  EXPECT_EQ(l4.pixels, bytes_of({0, 119, 255}));
}

TEST(ImageDecode, OneBitGrayPngIsABlackAndWhitePalette) {
  // Pillow's mode "1" is resized with NEAREST like P, and converts 0/1 to black/white.
  const Image bits = write_and_decode({5, 1, PNG_COLOR_TYPE_GRAY, 1, {1, 0, 1, 1, 0}});
  EXPECT_EQ(bits.mode, ColorMode::P);
  EXPECT_EQ(bits.pixels, bytes_of({1, 0, 1, 1, 0}));
  EXPECT_EQ(to_rgb(bits).pixels,
            bytes_of({255, 255, 255, 0, 0, 0, 255, 255, 255, 255, 255, 255, 0, 0, 0}));
}

TEST(ImageDecode, SixteenBitGrayPngIsRefused) {
  TempDir dir;
  write_png(dir / "deep.png", {2, 1, PNG_COLOR_TYPE_GRAY, 16, {0, 65535}});
  EXPECT_TRUE(contains(decode_error(dir / "deep.png"), "16-bit grayscale"));
}

TEST(ImageDecode, PalettePngKeepsIndices) {
  PngSpec spec{4, 2, PNG_COLOR_TYPE_PALETTE, 4, {0, 1, 2, 9, 2, 1, 0, 15}};
  spec.palette = {{10, 20, 30}, {40, 50, 60}, {70, 80, 90}};
  spec.palette_alpha = {0, 128};  // ignored by convert("RGB")
  const Image p = write_and_decode(spec);
  EXPECT_EQ(p.mode, ColorMode::P);
  EXPECT_EQ(p.pixels, bytes_of({0, 1, 2, 9, 2, 1, 0, 15}));
  ASSERT_EQ(p.palette.size(), 768u);
  // The PLTE entries, then Pillow's default gray ramp for the indices it does not define.
  EXPECT_EQ(std::vector<std::uint8_t>(p.palette.begin(), p.palette.begin() + 12),
            bytes_of({10, 20, 30, 40, 50, 60, 70, 80, 90, 3, 3, 3}));
  const Image rgb = to_rgb(p);
  EXPECT_EQ(std::vector<std::uint8_t>(rgb.pixels.begin() + 9, rgb.pixels.begin() + 12),
            bytes_of({9, 9, 9}));
}

TEST(ImageDecode, ColourPngsKeepTheirMode) {
  const std::vector<int> rgb = {1, 2, 3, 250, 251, 252};
  EXPECT_EQ(write_and_decode({2, 1, PNG_COLOR_TYPE_RGB, 8, rgb}).pixels,
            bytes_of({1, 2, 3, 250, 251, 252}));
  const Image rgba =
      write_and_decode({1, 2, PNG_COLOR_TYPE_RGB_ALPHA, 8, {1, 2, 3, 0, 4, 5, 6, 7}});
  EXPECT_EQ(rgba.mode, ColorMode::RGBA);
  EXPECT_EQ(rgba.pixels, bytes_of({1, 2, 3, 0, 4, 5, 6, 7}));
  const Image la = write_and_decode({2, 1, PNG_COLOR_TYPE_GRAY_ALPHA, 8, {9, 0, 200, 255}});
  EXPECT_EQ(la.mode, ColorMode::LA);
  EXPECT_EQ(la.pixels, bytes_of({9, 0, 200, 255}));
}

TEST(ImageDecode, SixteenBitPngsKeepTheHighByte) {
  const Image rgb = write_and_decode({1, 1, PNG_COLOR_TYPE_RGB, 16, {0x1234, 0xFF01, 0x00FF}});
  EXPECT_EQ(rgb.mode, ColorMode::RGB);
  EXPECT_EQ(rgb.pixels, bytes_of({0x12, 0xFF, 0x00}));
  const Image rgba =
      write_and_decode({1, 1, PNG_COLOR_TYPE_RGB_ALPHA, 16, {0x1234, 0xFF01, 0x00FF, 0x8080}});
  EXPECT_EQ(rgba.pixels, bytes_of({0x12, 0xFF, 0x00, 0x80}));
  // Pillow opens 16-bit gray + alpha as RGBA.
  const Image la =
      write_and_decode({2, 1, PNG_COLOR_TYPE_GRAY_ALPHA, 16, {0x1234, 0x80FF, 0xFE01, 0x7F00}});
  EXPECT_EQ(la.mode, ColorMode::RGBA);
  EXPECT_EQ(la.pixels, bytes_of({0x12, 0x12, 0x12, 0x80, 0xFE, 0xFE, 0xFE, 0x7F}));
}

TEST(ImageDecode, InterlacedPngGivesTheSamePixels) {
  PngSpec spec{13, 11, PNG_COLOR_TYPE_RGB, 8, {}};
  for (int i = 0; i < 13 * 11 * 3; ++i) spec.samples.push_back((i * 37) % 256);
  const Image plain = write_and_decode(spec);
  spec.interlaced = true;
  const Image interlaced = write_and_decode(spec);
  EXPECT_EQ(interlaced.pixels, plain.pixels);
  EXPECT_EQ(plain.pixels.size(), 13u * 11u * 3u);
}

TEST(ImageDecode, CmykJpegIsReadInvertedAsPillowDoes) {
  // A flat CMYK JPEG written by libjpeg (no Adobe inversion); Pillow reads it as "CMYK;I".
  const std::uint8_t written[4] = {10, 100, 200, 250};
  std::vector<std::uint8_t> row(16 * 4);
  for (std::size_t i = 0; i < row.size(); ++i) row[i] = written[i % 4];
  jpeg_compress_struct cinfo{};
  jpeg_error_mgr err{};
  cinfo.err = jpeg_std_error(&err);
  jpeg_create_compress(&cinfo);
  unsigned char* out = nullptr;
  unsigned long out_size = 0;
  jpeg_mem_dest(&cinfo, &out, &out_size);
  cinfo.image_width = 16;
  cinfo.image_height = 16;
  cinfo.input_components = 4;
  cinfo.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, 100, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW r = row.data();
    jpeg_write_scanlines(&cinfo, &r, 1);
  }
  jpeg_finish_compress(&cinfo);
  const std::vector<std::uint8_t> bytes(out, out + out_size);
  jpeg_destroy_compress(&cinfo);
  std::free(out);

  const Image cmyk = decode_image(bytes, "cmyk.jpg", kDefaultMaxImagePixels);
  EXPECT_EQ(cmyk.mode, ColorMode::CMYK);
  ASSERT_EQ(cmyk.pixels.size(), 16u * 16u * 4u);
  for (std::size_t i = 0; i < cmyk.pixels.size(); ++i)
    ASSERT_NEAR(cmyk.pixels[i], 255 - written[i % 4], 1) << "byte " << i;
}

}  // namespace
}  // namespace fmloc
