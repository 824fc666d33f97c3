#include "image/preprocess.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "image/decode.hpp"
#include "image/resize.hpp"
#include "io/safetensors.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

// The images of testdata/clip/images, by id (README section 5).
const std::string kImageIds[] = {"vpr_q1",
                                 "vpr_q3_portrait",
                                 "pillow_flower",
                                 "pillow_dogs_progressive",
                                 "pillow_hopper",
                                 "pillow_hopper_gray",
                                 "pillow_transparent_rgba",
                                 "pillow_hopper_palette",
                                 "derived_crop_235x224",
                                 "derived_tiny_q4_41x24"};
constexpr int kSizes[] = {224, 64, 96, 48};

// preprocess_reference.{safetensors,json}: what PIL and clip._transform produced for each image.
struct Reference {
  SafetensorsFile tensors{test::clip_testdata() / "preprocess_reference.safetensors"};
  nlohmann::json meta =
      nlohmann::json::parse(std::ifstream(test::clip_testdata() / "preprocess_reference.json"));

  const nlohmann::json& image(const std::string& id) const {
    for (const auto& image : meta.at("images"))
      if (image.at("id") == id) return image;
    throw std::runtime_error("no image " + id + " in preprocess_reference.json");
  }
};

const Reference& reference() {
  static const Reference r;
  return r;
}

// Equality with a U8 reference tensor of the given shape; on failure, how many bytes differ and by
// how much at most.
testing::AssertionResult same_bytes(const std::vector<std::uint8_t>& got,
                                    const std::vector<std::int64_t>& shape,
                                    const TensorInfo& want) {
  if (want.dtype != DType::U8 || want.shape != shape)
    return testing::AssertionFailure() << want.name << " is " << dtype_name(want.dtype)
                                       << want.shape_string() << ", ours has another shape";
  if (got.size() != want.nbytes)
    return testing::AssertionFailure()
           << want.name << ": " << got.size() << " bytes, want " << want.nbytes;
  std::size_t differ = 0, first = 0;
  int max_diff = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const int d = std::abs(int(got[i]) - int(want.data[i]));
    if (d == 0) continue;
    if (differ++ == 0) first = i;
    max_diff = std::max(max_diff, d);
  }
  if (differ == 0) return testing::AssertionSuccess();
  return testing::AssertionFailure()
         << want.name << ": " << differ << " of " << got.size() << " bytes differ, by up to "
         << max_diff << " levels; the first at byte " << first;
}

// Bit-for-bit equality with an F32 reference tensor.
testing::AssertionResult same_floats(const std::vector<float>& got, const TensorInfo& want) {
  if (want.dtype != DType::F32 || want.nbytes != got.size() * sizeof(float))
    return testing::AssertionFailure()
           << want.name << " is " << dtype_name(want.dtype) << want.shape_string() << ", ours has "
           << got.size() << " floats";
  std::size_t differ = 0;
  double max_diff = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    float v;
    std::memcpy(&v, want.data + i * sizeof(float), sizeof v);
    if (std::memcmp(&v, &got[i], sizeof v) == 0) continue;
    ++differ;
    max_diff = std::max(max_diff, std::abs(double(v) - got[i]));
  }
  if (differ == 0) return testing::AssertionSuccess();
  return testing::AssertionFailure() << want.name << ": " << differ << " of " << got.size()
                                     << " floats differ, by up to " << max_diff;
}

std::vector<std::int64_t> hwc(const Image& image, int channels) {
  return {image.height, image.width, channels};
}

class ImageReference : public testing::TestWithParam<std::string> {
 protected:
  const nlohmann::json& meta() const { return reference().image(GetParam()); }
  const TensorInfo& tensor(const std::string& suffix) const {
    return reference().tensors.at(GetParam() + "." + suffix);
  }
  Image decode() const {
    return decode_image_file(test::clip_testdata() / meta().at("file").get<std::string>());
  }
};

TEST_P(ImageReference, DecodeMatchesPillow) {
  const Image image = decode();
  EXPECT_EQ(mode_name(image.mode), meta().at("mode").get<std::string>());
  EXPECT_EQ(image.width, meta().at("size_wh")[0]);
  EXPECT_EQ(image.height, meta().at("size_wh")[1]);
  EXPECT_TRUE(same_bytes(to_rgb(image).pixels, hwc(image, 3), tensor("decoded_rgb")));
  if (image.mode != ColorMode::RGB) {
    EXPECT_TRUE(same_bytes(image.pixels, hwc(image, image.channels()), tensor("decoded_native")));
  }
  if (image.mode == ColorMode::P) {
    EXPECT_TRUE(same_bytes(image.palette, {256, 3}, tensor("palette")));
  }
}

TEST_P(ImageReference, PreprocessMatchesClipTransform) {
  const Image image = decode();
  for (int n : kSizes) {
    SCOPED_TRACE("size " + std::to_string(n));
    const std::string s = "s" + std::to_string(n) + ".";
    const nlohmann::json& want = meta().at("sizes").at(std::to_string(n));

    const ImageSize size = shorter_side_size(image.width, image.height, n);
    EXPECT_EQ(size.width, want.at("resized_wh")[0]);
    EXPECT_EQ(size.height, want.at("resized_wh")[1]);
    const Image resized = resize_shorter_side(image, n);
    ASSERT_EQ(resized.mode, image.mode);
    if (image.mode != ColorMode::RGB) {
      EXPECT_TRUE(
          same_bytes(resized.pixels, hwc(resized, image.channels()), tensor(s + "resized_native")));
    }
    const TensorInfo& resized_rgb = tensor(s + "resized_rgb");
    EXPECT_TRUE(same_bytes(to_rgb(resized).pixels, hwc(resized, 3), resized_rgb));

    // The crop offsets, against the reference's own resized image.
    const int top = want.at("crop_top"), left = want.at("crop_left");
    std::vector<std::uint8_t> crop_want;
    for (int y = top; y < top + n; ++y) {
      const std::uint8_t* row = resized_rgb.data + (std::size_t(y) * size.width + left) * 3;
      crop_want.insert(crop_want.end(), row, row + std::size_t(n) * 3);
    }
    const Image cropped = to_rgb(center_crop(resized, n));
    EXPECT_EQ(cropped.pixels, crop_want)
        << "crop offsets differ from top " << top << ", left " << left;

    std::vector<float> pixel_values(3 * std::size_t(n) * n);
    preprocess_image(image, {n, {}}, pixel_values.data());
    EXPECT_TRUE(same_floats(pixel_values, tensor(s + "pixel_values")));
  }
}

INSTANTIATE_TEST_SUITE_P(, ImageReference, testing::ValuesIn(kImageIds),
                         [](const testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

TEST(ImageReferenceData, CoversEveryImage) {
  std::set<std::string> ours(std::begin(kImageIds), std::end(kImageIds)), listed, files;
  for (const auto& image : reference().meta.at("images")) {
    listed.insert(image.at("id").get<std::string>());
    files.insert(std::filesystem::path(image.at("file").get<std::string>()).filename());
  }
  EXPECT_EQ(ours, listed);
  std::set<std::string> on_disk;
  for (const auto& entry : std::filesystem::directory_iterator(test::clip_testdata() / "images"))
    on_disk.insert(entry.path().filename());
  EXPECT_EQ(on_disk, files);
  EXPECT_EQ(reference().meta.at("sizes"), nlohmann::json(kSizes));
}

// ---- the steps on their own --------------------------------------------------------------------

Image make_image(ColorMode mode, int width, int height, std::vector<std::uint8_t> pixels) {
  Image image;
  image.mode = mode;
  image.width = width;
  image.height = height;
  image.pixels = std::move(pixels);
  if (mode == ColorMode::P) {
    image.palette.resize(256 * 3);
    for (int i = 0; i < 256 * 3; ++i) image.palette[i] = static_cast<std::uint8_t>(255 - i / 3);
  }
  return image;
}

Image random_image(ColorMode mode, int width, int height, std::mt19937& rng) {
  std::vector<std::uint8_t> pixels(std::size_t(width) * height * channels(mode));
  for (auto& v : pixels) v = static_cast<std::uint8_t>(rng());
  return make_image(mode, width, height, std::move(pixels));
}

TEST(ImagePreprocess, ShorterSideSizeTruncatesLikeTorchvision) {
  EXPECT_EQ(shorter_side_size(614, 480, 224), (ImageSize{286, 224}));
  EXPECT_EQ(shorter_side_size(480, 768, 224), (ImageSize{224, 358}));
  EXPECT_EQ(shorter_side_size(128, 128, 224), (ImageSize{224, 224}));
  EXPECT_EQ(shorter_side_size(3, 10, 224), (ImageSize{224, 746}));  // 746.67
  EXPECT_EQ(shorter_side_size(4000, 3000, 224), (ImageSize{298, 224}));
  EXPECT_THROW(shorter_side_size(0, 10, 224), std::invalid_argument);
  EXPECT_THROW(shorter_side_size(1, 100000000, 224), Error);  // too elongated for an int
}

TEST(ImagePreprocess, CenterCropRoundsHalfToEven) {
  struct Case {
    int width, size, left;  // left = int(round((width - size) / 2.0))
  };
  for (const Case c : {Case{235, 224, 6},
                       {226, 224, 1},
                       {227, 224, 2},
                       {229, 224, 2},
                       {81, 64, 8},
                       {61, 48, 6},
                       {67, 64, 2}}) {
    // Each pixel holds its column, so the first output pixel is the left offset.
    std::vector<std::uint8_t> pixels(std::size_t(c.width) * c.size);
    for (std::size_t i = 0; i < pixels.size(); ++i)
      pixels[i] = static_cast<std::uint8_t>(i % c.width);
    const Image cropped = center_crop(make_image(ColorMode::L, c.width, c.size, pixels), c.size);
    EXPECT_EQ(cropped.pixels[0], c.left) << "width " << c.width << ", crop " << c.size;
    // The same offset applies to rows.
    const Image transposed = center_crop(make_image(ColorMode::L, c.size, c.width, pixels), c.size);
    EXPECT_EQ(transposed.pixels[0], pixels[std::size_t(c.left) * c.size])
        << "height " << c.width << ", crop " << c.size;
  }
}

TEST(ImagePreprocess, CenterCropPadsLikeTorchvision) {
  // 3x10 to 6: the width is padded by (6 - 3) // 2 = 1 on the left and 2 on the right; then
  // top = round((10 - 6) / 2) = 2.
  std::vector<std::uint8_t> pixels(30);
  for (int i = 0; i < 30; ++i) pixels[i] = static_cast<std::uint8_t>(i + 1);
  for (ColorMode mode : {ColorMode::L, ColorMode::P}) {
    const Image cropped = center_crop(make_image(mode, 3, 10, pixels), 6);
    ASSERT_EQ(cropped.width, 6);
    ASSERT_EQ(cropped.height, 6);
    for (int y = 0; y < 6; ++y)
      for (int x = 0; x < 6; ++x) {
        const int want = x >= 1 && x <= 3 ? pixels[(y + 2) * 3 + x - 1] : 0;  // P: index 0
        EXPECT_EQ(cropped.pixels[y * 6 + x], want) << "x " << x << ", y " << y;
      }
    EXPECT_EQ(cropped.palette.size(), mode == ColorMode::P ? 768u : 0u);
  }
  // Smaller in both directions: only padding, the smaller half on the left and top.
  const Image rgba = make_image(ColorMode::RGBA, 1, 2, {1, 2, 3, 4, 5, 6, 7, 8});
  const Image padded = center_crop(rgba, 4);
  std::vector<std::uint8_t> want(4 * 4 * 4, 0);
  std::copy_n(rgba.pixels.begin(), 4, want.begin() + (1 * 4 + 1) * 4);
  std::copy_n(rgba.pixels.begin() + 4, 4, want.begin() + (2 * 4 + 1) * 4);
  EXPECT_EQ(padded.pixels, want);
}

TEST(ImagePreprocess, ToRgbFollowsPillowConvert) {
  EXPECT_EQ(to_rgb(make_image(ColorMode::L, 2, 1, {7, 200})).pixels,
            (std::vector<std::uint8_t>{7, 7, 7, 200, 200, 200}));
  EXPECT_EQ(to_rgb(make_image(ColorMode::LA, 2, 1, {7, 0, 200, 9})).pixels,
            (std::vector<std::uint8_t>{7, 7, 7, 200, 200, 200}));
  // No compositing: the colour under alpha 0 is kept.
  EXPECT_EQ(to_rgb(make_image(ColorMode::RGBA, 2, 1, {1, 2, 3, 0, 4, 5, 6, 255})).pixels,
            (std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(to_rgb(make_image(ColorMode::P, 2, 1, {0, 3})).pixels,
            (std::vector<std::uint8_t>{255, 255, 255, 252, 252, 252}));
  // Pillow 9.4 Image.fromarray(cmyk, "CMYK").convert("RGB") for these six pixels.
  const Image cmyk =
      make_image(ColorMode::CMYK, 6, 1, {0,   0,   0,  0,   255, 0,   0,   0,   10,  20,  30,  40,
                                         200, 100, 50, 255, 128, 128, 128, 128, 255, 255, 255, 0});
  EXPECT_EQ(to_rgb(cmyk).pixels, (std::vector<std::uint8_t>{255, 255, 255, 0, 255, 255, 207, 198,
                                                            190, 0, 0, 0, 63, 63, 63, 0, 0, 0}));
}

TEST(ImagePreprocess, LaResizesPremultipliedLikePillow) {
  // A 6x5 LA image and Pillow 9.4's Image.resize(..., BICUBIC) of it, down and up.
  const std::vector<std::uint8_t> gray = {0,   40,  80,  120, 160, 200, 13,  53,  93,  133,
                                          173, 213, 26,  66,  106, 146, 186, 226, 39,  79,
                                          119, 159, 199, 239, 52,  92,  132, 172, 212, 252};
  const std::vector<std::uint8_t> alpha = {0,   42,  79,  116, 153, 190, 227, 255, 45,  82,
                                           119, 156, 193, 230, 11,  48,  85,  122, 159, 196,
                                           233, 14,  51,  88,  125, 162, 199, 236, 17,  54};
  std::vector<std::uint8_t> pixels;
  for (std::size_t i = 0; i < gray.size(); ++i) pixels.insert(pixels.end(), {gray[i], alpha[i]});
  const Image la = make_image(ColorMode::LA, 6, 5, pixels);
  EXPECT_EQ(resize(la, 4, 3).pixels,
            (std::vector<std::uint8_t>{27,  112, 66,  85,  141, 110, 193, 167, 40,  223, 82,  120,
                                       173, 47,  215, 111, 59,  149, 118, 206, 170, 108, 249, 47}));
  EXPECT_EQ(
      resize(la, 9, 7).pixels,
      (std::vector<std::uint8_t>{
          0,  0,   0,  4,   48, 37,  73,  73,  100, 101, 127, 124, 152, 149, 182, 177, 201, 194,
          9,  128, 32, 151, 53, 152, 70,  72,  113, 72,  133, 105, 158, 130, 190, 158, 208, 175,
          11, 234, 38, 255, 58, 238, 66,  54,  146, 33,  145, 79,  170, 103, 200, 131, 218, 148,
          22, 191, 48, 223, 68, 205, 77,  36,  182, 14,  151, 54,  177, 79,  209, 107, 228, 124,
          32, 167, 54, 187, 82, 207, 112, 195, 118, 88,  255, 1,   193, 50,  218, 84,  237, 100,
          41, 140, 62, 156, 93, 189, 118, 234, 141, 180, 180, 92,  191, 40,  239, 49,  244, 73,
          48, 121, 70, 138, 99, 166, 126, 190, 157, 240, 173, 223, 182, 42,  255, 21,  255, 54}));
}

TEST(ImagePreprocess, CmykResizesEachChannelLikeL) {
  std::mt19937 rng(3);
  const Image cmyk = random_image(ColorMode::CMYK, 37, 23, rng);
  const Image resized = resize(cmyk, 16, 41);
  for (int c = 0; c < 4; ++c) {
    std::vector<std::uint8_t> channel;
    for (std::size_t i = c; i < cmyk.pixels.size(); i += 4) channel.push_back(cmyk.pixels[i]);
    const Image l = resize(make_image(ColorMode::L, 37, 23, channel), 16, 41);
    for (std::size_t i = 0; i < l.pixels.size(); ++i)
      ASSERT_EQ(resized.pixels[i * 4 + c], l.pixels[i]) << "channel " << c << ", pixel " << i;
  }
}

TEST(ImagePreprocess, ResizeRegionMatchesCropOfFullResize) {
  std::mt19937 rng(7);
  for (ColorMode mode :
       {ColorMode::L, ColorMode::LA, ColorMode::RGB, ColorMode::RGBA, ColorMode::P}) {
    const Image image = random_image(mode, 53, 31, rng);
    for (auto [width, height] : {std::pair{20, 12}, {53, 70}, {140, 31}, {9, 100}}) {
      const Image full = resize(image, width, height);
      ASSERT_EQ(full.pixels.size(), std::size_t(width) * height * image.channels());
      for (int trial = 0; trial < 5; ++trial) {
        const int w = 1 + int(rng() % width), h = 1 + int(rng() % height);
        const Region region{int(rng() % (width - w + 1)), int(rng() % (height - h + 1)), w, h};
        EXPECT_EQ(resize_region(image, width, height, region).pixels, crop(full, region).pixels)
            << mode_name(mode) << " to " << width << "x" << height << ", region " << region.left
            << "," << region.top << " " << w << "x" << h;
      }
    }
  }
}

TEST(ImagePreprocess, UnchangedSizeIsNotResampled) {
  std::mt19937 rng(5);
  const Image image = random_image(ColorMode::RGBA, 12, 7, rng);  // premultiplying would change it
  EXPECT_EQ(resize(image, 12, 7).pixels, image.pixels);
  EXPECT_EQ(resize_shorter_side(image, 7).pixels, image.pixels);
}

TEST(ImagePreprocess, RejectsBadArguments) {
  Image broken = make_image(ColorMode::RGB, 4, 4, std::vector<std::uint8_t>(47));
  EXPECT_THROW(resize(broken, 2, 2), std::invalid_argument);
  EXPECT_THROW(to_rgb(broken), std::invalid_argument);
  Image no_palette = make_image(ColorMode::P, 2, 2, std::vector<std::uint8_t>(4));
  no_palette.palette.clear();
  EXPECT_THROW(to_rgb(no_palette), std::invalid_argument);
  const Image ok = make_image(ColorMode::L, 4, 4, std::vector<std::uint8_t>(16));
  EXPECT_THROW(resize(ok, 0, 2), std::invalid_argument);
  EXPECT_THROW(resize_region(ok, 8, 8, {4, 4, 5, 1}), std::invalid_argument);
  EXPECT_THROW(center_crop(ok, 0), std::invalid_argument);
  EXPECT_THROW(crop(ok, {0, 0, 0, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace fmloc
