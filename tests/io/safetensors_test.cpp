#include "io/safetensors.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::TempDir;

std::string file_with_header(const std::string& json, const std::string& data) {
  std::string out(8, '\0');
  std::uint64_t n = json.size();
  std::memcpy(out.data(), &n, 8);
  return out + json + data;
}

std::string expect_error(const std::filesystem::path& path) {
  try {
    SafetensorsFile file(path);
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for " << path;
  return {};
}

TEST(Safetensors, RoundTripsWrittenTensors) {
  TempDir dir;
  SafetensorsWriter w;
  std::vector<float> a = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f, 8.0f};
  std::vector<std::int32_t> ids = {49406, 320, 49407};
  w.add_f32("a", {2, 3}, a);
  w.add_i32("ids", {3}, ids);
  w.set_metadata("format", "pt");
  w.write(dir / "x.safetensors");

  SafetensorsFile f(dir / "x.safetensors");
  ASSERT_EQ(f.tensors().size(), 2u);
  EXPECT_EQ(f.tensors()[0].name, "a");
  EXPECT_EQ(f.at("a").shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(f.to_f32(f.at("a")), a);
  EXPECT_EQ(f.to_i64(f.at("ids")), (std::vector<std::int64_t>{49406, 320, 49407}));
  EXPECT_EQ(f.metadata().at("format"), "pt");
  EXPECT_EQ(f.find("b"), nullptr);
  EXPECT_THROW(f.at("b"), Error);
}

TEST(Safetensors, F16TensorsConvertLikeTheScalarConversionAndReleaseKeepsThem) {
  // Every bit pattern but NaNs, at an odd offset and length so that the vector loop's tail runs.
  std::vector<std::uint16_t> halves;
  for (std::uint32_t h = 0; h < 0x10000; ++h)
    if ((h & 0x7c00) != 0x7c00 || (h & 0x3ff) == 0) halves.push_back(static_cast<std::uint16_t>(h));
  halves.push_back(0x3555);
  TempDir dir;
  SafetensorsWriter w;
  w.add("pad", DType::U8, {2}, std::vector<std::uint8_t>{1, 2});
  w.add("h", DType::F16, {static_cast<std::int64_t>(halves.size())},
        {reinterpret_cast<const std::uint8_t*>(halves.data()), 2 * halves.size()});
  w.write(dir / "h.safetensors");
  const SafetensorsFile f(dir / "h.safetensors");
  for (int pass = 0; pass < 2; ++pass) {
    const std::vector<float> values = f.to_f32(f.at("h"));
    ASSERT_EQ(values.size(), halves.size());
    for (std::size_t i = 0; i < halves.size(); ++i)
      ASSERT_EQ(std::bit_cast<std::uint32_t>(values[i]), std::bit_cast<std::uint32_t>(f16_to_f32(halves[i]))) << i;
    f.release(f.at("h"));  // the second pass reads the pages again from the file
  }
}

TEST(Safetensors, HalfPrecisionConversion) {
  EXPECT_EQ(f16_to_f32(0x3c00), 1.0f);
  EXPECT_EQ(f16_to_f32(0xc000), -2.0f);
  EXPECT_EQ(f16_to_f32(0x0001), std::ldexp(1.0f, -24));  // smallest subnormal
  EXPECT_EQ(f16_to_f32(0x7bff), 65504.0f);
  EXPECT_TRUE(std::isinf(f16_to_f32(0x7c00)));
  EXPECT_EQ(bf16_to_f32(0x3f80), 1.0f);
  EXPECT_EQ(bf16_to_f32(0xc0a0), -5.0f);
}

TEST(Safetensors, ReadsTheReferenceModels) {
  SafetensorsFile f(test::clip_testdata() / "tiny-a" / "model.safetensors");
  const auto& scale = f.at("logit_scale");
  EXPECT_TRUE(scale.shape.empty());
  EXPECT_NEAR(f.to_f32(scale)[0], 2.66015625f, 1e-7);
}

TEST(Safetensors, RejectsCorruptFiles) {
  TempDir dir;
  const std::string good = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  struct Case {
    std::string name, bytes, expect;
  } cases[] = {
      {"empty", "", "not a safetensors file"},
      {"short", "abc", "not a safetensors file"},
      {"header_beyond", file_with_header(good, "12345678").substr(0, 20), "beyond the file"},
      {"bad_json", file_with_header("{\"a\":", ""), "header: invalid JSON"},
      {"not_object", file_with_header("[1,2]", ""), "not a JSON object"},
      {"bad_dtype", file_with_header(R"({"a":{"dtype":"F8","shape":[2],"data_offsets":[0,2]}})", "ab"),
       "unsupported dtype"},
      {"bad_shape", file_with_header(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", "abcd"),
       "not a list of sizes"},
      {"out_of_range", file_with_header(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", "1234"),
       "out of range"},
      {"size_mismatch", file_with_header(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", "12345678"),
       "needs 12"},
      {"overlap",
       file_with_header(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                        "12345678"),
       "overlap"},
      {"hole",
       file_with_header(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", "12345678"),
       "unused bytes"},
      {"trailing", file_with_header(good, "12345678xyz"), "trailing bytes"},
      {"truncated", file_with_header(good, "12345678").substr(0, 8 + good.size() + 5), "out of range"},
  };
  for (const auto& c : cases) {
    const auto path = dir / (c.name + ".safetensors");
    test::write_bytes(path, c.bytes);
    const std::string message = expect_error(path);
    EXPECT_NE(message.find(c.expect), std::string::npos) << c.name << ": " << message;
    EXPECT_NE(message.find(path.string()), std::string::npos) << c.name << ": " << message;
  }
}

}  // namespace
}  // namespace fmloc
