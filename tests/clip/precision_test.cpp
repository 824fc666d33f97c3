// Reduced precision (ClipOptions::precision): bf16 rounding, where it runs and where it refuses,
// and its accuracy against fp32 on the test data's models, images and prompts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "clip/clip_model_access.hpp"
#include "clip/linear.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

TEST(Bf16, RoundsToNearestEven) {
  EXPECT_EQ(to_bf16(1.0f), 0x3f80);
  EXPECT_EQ(from_bf16(to_bf16(1.0f + 0x1p-8f)), 1.0f);               // a tie: down to the even 1.0
  EXPECT_EQ(from_bf16(to_bf16(1.0f + 3 * 0x1p-8f)), 1.0f + 0x1p-6f);  // a tie: up to the even neighbour
  EXPECT_EQ(from_bf16(to_bf16(1.0f + 0x1p-8f + 0x1p-20f)), 1.0f + 0x1p-7f);  // past the tie: up
  EXPECT_EQ(from_bf16(to_bf16(-2.5f)), -2.5f);                       // exact values stay
  EXPECT_TRUE(std::isnan(from_bf16(to_bf16(std::numeric_limits<float>::quiet_NaN()))));
  EXPECT_TRUE(std::isinf(from_bf16(to_bf16(std::numeric_limits<float>::infinity()))));
  EXPECT_TRUE(std::isinf(from_bf16(to_bf16(std::numeric_limits<float>::max()))));  // rounds past the largest bf16
}

TEST(Bf16, RefusedWithoutBf16InstructionsAndSaysWhy) {
  for (const char* isa : {"avx2", "avx512_core", "avx512_core_vnni", "avx2_vnni"}) {
    const std::string why = bf16_unsupported_reason(isa);
    EXPECT_NE(why.find("needs a CPU with avx512_bf16 or AMX"), std::string::npos) << why;
    EXPECT_NE(why.find(std::string("this one with ") + isa), std::string::npos) << why;
  }
  EXPECT_EQ(bf16_unsupported_reason("avx512_core_bf16"), "");
  EXPECT_EQ(bf16_unsupported_reason("avx512_core_amx"), "");
  EXPECT_EQ(precision_unsupported_reason(Precision::Fp32), "");
}

TEST(Bf16, RunsWhereTheCpuHasItAndRefusesElsewhere) {
  const fs::path dir = test::clip_testdata() / "tiny-a";
  const std::string why = precision_unsupported_reason(Precision::Bf16);
  EXPECT_EQ(why, bf16_unsupported_reason(kernel_isa()));
  if (why.empty()) {
    ClipModel model = ClipModel::load(dir, {.precision = Precision::Bf16});
    const Matrix embeds = model.encode_texts(std::vector<std::string>{"a photo of a chair"}).embeds;
    EXPECT_TRUE(std::ranges::all_of(embeds.data, [](float v) { return std::isfinite(v); }));
  } else {
    try {
      ClipModel::load(dir, {.precision = Precision::Bf16});
      FAIL() << "bf16 loaded on a CPU oneDNN runs with " << kernel_isa();
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), "ClipOptions::precision: " + why);
    }
  }
}

TEST(Bf16, PrecisionNames) {
  EXPECT_EQ(precision_name(Precision::Fp32), "fp32");
  EXPECT_EQ(precision_name(Precision::Bf16), "bf16");
  EXPECT_EQ(precision_from_name("bf16"), Precision::Bf16);
  EXPECT_EQ(precision_from_name("fp32"), Precision::Fp32);
  EXPECT_EQ(precision_from_name("BF16"), std::nullopt);
  EXPECT_EQ(precision_from_name("fp16"), std::nullopt);
}

// The rows' cosines between a and b, the smallest and the mean.
struct Cosines {
  double min = 1, mean = 0;
};
Cosines row_cosines(const Matrix& a, const Matrix& b) {
  const Matrix na = normalize_rows(a), nb = normalize_rows(b);
  Cosines c;
  for (int r = 0; r < a.rows; ++r) {
    double dot = 0;
    for (int i = 0; i < a.cols; ++i) dot += double(na.row(r)[i]) * nb.row(r)[i];
    c.min = std::min(c.min, dot);
    c.mean += dot / a.rows;
  }
  return c;
}

// The top-5 labels of each image by CLIP logits.
std::vector<std::set<int>> top5(const Matrix& logits) {
  std::vector<std::set<int>> out;
  for (int r = 0; r < logits.rows; ++r) {
    std::vector<int> order(logits.cols);
    for (int i = 0; i < logits.cols; ++i) order[i] = i;
    std::partial_sort(order.begin(), order.begin() + 5, order.end(),
                      [&](int a, int b) { return logits.row(r)[a] > logits.row(r)[b]; });
    out.emplace_back(order.begin(), order.begin() + 5);
  }
  return out;
}

// The share of top-5 labels two runs agree on, over all images.
double top5_agreement(const Matrix& a, const Matrix& b) {
  const auto ta = top5(a), tb = top5(b);
  int shared = 0;
  for (std::size_t i = 0; i < ta.size(); ++i)
    for (int label : ta[i]) shared += tb[i].count(label) ? 1 : 0;
  return shared / (5.0 * ta.size());
}

struct Encoded {
  Matrix images, prompts, labels;
};

Encoded encode(ClipModel& model, const std::vector<fs::path>& images, const std::vector<std::string>& prompts,
               const std::vector<std::string>& labels) {
  std::vector<std::string> label_prompts;
  for (const auto& l : labels) label_prompts.push_back("a photo of a " + l);
  return {model.encode_images(images).embeds, model.encode_texts(prompts).embeds, model.encode_texts(label_prompts).embeds};
}

// Tolerances of bf16 (8-bit significand: relative rounding 2^-9) against fp32 on these random-weight
// models; the measured values (printed) are in docs/performance.md.
constexpr double kMinCosine = 0.999;
constexpr double kMinTop5Agreement = 0.90;
// The emulation against oneDNN's bf16 kernels: the same roundings, other accumulation order.
constexpr double kMinEmulationCosine = 0.9999;

class Bf16Accuracy : public testing::TestWithParam<std::string> {};

TEST_P(Bf16Accuracy, StaysCloseToFp32) {
  const fs::path dir = test::clip_testdata() / GetParam();
  const nlohmann::json meta = nlohmann::json::parse(read_file(dir / "reference.json"));
  std::vector<std::string> prompts;
  for (const auto& t : meta["texts"]) prompts.push_back(t["text"]);
  std::vector<fs::path> images;
  for (const auto& entry : fs::directory_iterator(test::clip_testdata() / "images")) images.push_back(entry.path());
  std::ranges::sort(images);
  const std::vector<std::string> labels = default_object_labels();  // data/coco_labels.txt + data/indoor_labels.txt

  ClipModel fp32 = ClipModel::load(dir);
  ClipModel emulated = ClipModelAccess::load(dir, {}, KernelPrecision::Bf16Emulated);
  const Encoded reference = encode(fp32, images, prompts, labels);
  const Encoded rounded = encode(emulated, images, prompts, labels);
  const float scale = fp32.logit_scale_exp();
  const auto check = [&](const Encoded& e, const char* path) {
    const Cosines image = row_cosines(e.images, reference.images), text = row_cosines(e.prompts, reference.prompts),
                  label = row_cosines(e.labels, reference.labels);
    const double agreement =
        top5_agreement(clip_logits(e.images, e.labels, scale), clip_logits(reference.images, reference.labels, scale));
    std::printf("%s %s: image cosine min %.5f mean %.5f, prompt cosine min %.5f mean %.5f, label cosine min %.5f, "
                "top-5 agreement %.3f (%d images, %zu labels)\n",
                GetParam().c_str(), path, image.min, image.mean, text.min, text.mean, label.min, agreement,
                e.images.rows, labels.size());
    EXPECT_GE(image.min, kMinCosine) << path;
    EXPECT_GE(text.min, kMinCosine) << path;
    EXPECT_GE(label.min, kMinCosine) << path;
    EXPECT_GE(agreement, kMinTop5Agreement) << path;
  };
  check(rounded, "emulated");
  if (precision_unsupported_reason(Precision::Bf16).empty()) {
    ClipModel bf16 = ClipModel::load(dir, {.precision = Precision::Bf16});
    const Encoded hardware = encode(bf16, images, prompts, labels);
    check(hardware, "oneDNN bf16");
    EXPECT_GE(row_cosines(hardware.images, rounded.images).min, kMinEmulationCosine);
    EXPECT_GE(row_cosines(hardware.prompts, rounded.prompts).min, kMinEmulationCosine);
  }
}

INSTANTIATE_TEST_SUITE_P(TestModels, Bf16Accuracy, testing::Values("tiny-a", "tiny-b", "tiny-d", "wide-1"),
                         [](const auto& info) {
                           std::string name = info.param;
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace
}  // namespace fmloc
