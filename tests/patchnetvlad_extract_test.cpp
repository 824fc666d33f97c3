// Patch-NetVLAD extraction against the official code's outputs (testdata/patchnetvlad, README
// sections 6 and 7): the preprocessing byte for byte, conv5_3, the pooling's steps, and every file
// feature_extract.py writes.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fmloc/log.hpp"
#include "image/decode.hpp"
#include "image/preprocess.hpp"
#include "image/resize.hpp"
#include "io/npy.hpp"
#include "patchnetvlad/preprocess.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

const std::filesystem::path& data() {
  static const std::filesystem::path path = test::testdata("patchnetvlad");
  return path;
}
const std::filesystem::path& reference() {
  static const std::filesystem::path path = data() / "reference";
  return path;
}

const std::string kImages[] = {"tokyo_db", "vpr_q1", "flower", "dogs_progressive",
                               "q_tokyo_crop", "q_vpr_q1_photometric", "q_flower_crop"};

std::filesystem::path image_file(const std::string& name) {
  for (const char* ext : {".png", ".jpg"})
    if (std::filesystem::exists(data() / "images" / (name + ext))) return data() / "images" / (name + ext);
  throw std::runtime_error("no image " + name);
}

std::vector<std::uint64_t> shape_of(const NpyFile& file) { return file.header().shape; }

testing::AssertionResult same_bytes(const std::vector<std::uint8_t>& got, const std::filesystem::path& want_file) {
  const NpyFile want(want_file);
  if (want.header().dtype != NpyDtype{'u', 1} || want.header().elements() != got.size())
    return testing::AssertionFailure() << want_file << " has " << want.header().elements() << " bytes, ours " << got.size();
  std::size_t differ = 0;
  for (std::size_t i = 0; i < got.size(); ++i) differ += got[i] != want.data()[i];
  if (differ == 0) return testing::AssertionSuccess();
  return testing::AssertionFailure() << want_file << ": " << differ << " of " << got.size() << " bytes differ";
}

// max |got - want| / max |want| within `tolerance`, over the reference file's elements.
testing::AssertionResult close_to(const float* got, std::size_t n, const std::filesystem::path& want_file,
                                  double tolerance) {
  const NpyFile want(want_file);
  if (want.header().elements() != n)
    return testing::AssertionFailure() << want_file << " has " << want.header().elements() << " values, ours " << n;
  double scale = 0, worst = 0;
  for (std::size_t i = 0; i < n; ++i) {
    scale = std::max(scale, std::abs(want.value(i)));
    worst = std::max(worst, std::abs(want.value(i) - got[i]));
  }
  if (!(worst <= tolerance * scale))
    return testing::AssertionFailure() << want_file.filename() << ": max|diff| / max|ref| = " << worst / scale;
  std::printf("%s: %.3g\n", want_file.filename().c_str(), worst / scale);
  return testing::AssertionSuccess();
}

TEST(PatchNetVladPreprocess, DecodeMatchesPillow) {
  for (const std::string& name : kImages)
    EXPECT_TRUE(same_bytes(decode_image_file(image_file(name)).pixels, reference() / "preprocess/decoded" / (name + ".npy")));
}

TEST(PatchNetVladPreprocess, BilinearResizeMatchesPillowBitForBit) {
  for (const std::string& name : kImages) {
    const Image decoded = decode_image_file(image_file(name));
    for (const auto& [w, h] : {std::pair{640, 480}, std::pair{400, 300}}) {
      const Image resized = patchnetvlad_resized(decoded, w, h, name);
      ASSERT_EQ(resized.width, w);
      ASSERT_EQ(resized.height, h);
      EXPECT_TRUE(same_bytes(resized.pixels, reference() / "preprocess" / fmt::format("{}x{}", w, h) / (name + ".npy")));
    }
  }
}

// The official loader cannot read grey images; fmloc converts them to RGB and says so, then resizes
// as for an RGB image.
TEST(PatchNetVladPreprocess, GreyImagesAreConvertedToRgbWithAWarning) {
  std::vector<std::string> warnings;
  set_log_callback([&](LogLevel, std::string_view m) { warnings.emplace_back(m); });
  Image grey{.width = 3, .height = 2, .mode = ColorMode::L, .pixels = {0, 50, 100, 150, 200, 250}};
  const Image resized = patchnetvlad_resized(grey, 6, 4, "grey.png");
  set_log_callback({});
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("grey.png: a L image, converted to RGB"), std::string::npos) << warnings[0];
  EXPECT_EQ(resized.mode, ColorMode::RGB);
  EXPECT_EQ(resized.pixels, resize(to_rgb(grey), 6, 4, ResampleFilter::Bilinear).pixels);
  EXPECT_EQ(patchnetvlad_resized(grey, 0, 0, "grey.png").pixels, to_rgb(grey).pixels);  // 0: no resize
}

// ToTensor and Normalize: (u8 / 255 - mean) / std in float32, channels first.
TEST(PatchNetVladPreprocess, NormalizesChannelsFirst) {
  const Image rgb{.width = 2, .height = 1, .mode = ColorMode::RGB, .pixels = {0, 128, 255, 10, 20, 30}};
  PatchNetVladInput input;
  patchnetvlad_normalize(rgb, input);
  ASSERT_EQ(input.chw.size(), 6u);
  EXPECT_EQ(input.chw[0], (0.0f / 255.0f - 0.485f) / 0.229f);
  EXPECT_EQ(input.chw[1], (10.0f / 255.0f - 0.485f) / 0.229f);
  EXPECT_EQ(input.chw[2], (128.0f / 255.0f - 0.456f) / 0.224f);
  EXPECT_EQ(input.chw[5], (30.0f / 255.0f - 0.406f) / 0.225f);
}

}  // namespace
}  // namespace fmloc
