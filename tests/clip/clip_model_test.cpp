#include "fmloc/clip.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "fmloc/core.hpp"
#include "io/safetensors.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

// max|a - b| / max|ref|, the measure of the test data's README (section 9).
double relative_difference(std::span<const float> actual, std::span<const float> expected) {
  double worst = 0, scale = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    worst = std::max(worst, std::abs(double(actual[i]) - expected[i]));
    scale = std::max(scale, std::abs(double(expected[i])));
  }
  return worst / scale;
}

constexpr double kTolerance = 2e-4;  // README section 9: ~100x the difference of two correct fp32 implementations

struct Reference {
  SafetensorsFile file;
  nlohmann::json meta;
  explicit Reference(const fs::path& dir)
      : file(dir / "reference.safetensors"), meta(nlohmann::json::parse(read_file(dir / "reference.json"))) {}
  std::vector<float> f32(const std::string& name) const { return file.to_f32(file.at(name)); }
  Matrix matrix(const std::string& name) const {
    const auto& t = file.at(name);
    Matrix m(static_cast<int>(t.shape[0]), static_cast<int>(t.numel() / t.shape[0]));
    m.data = f32(name);
    return m;
  }
};

struct ModelCase {
  std::string model;
  WeightLayout layout;
};

void PrintTo(const ModelCase& c, std::ostream* os) { *os << c.model << (c.layout == WeightLayout::HuggingFace ? " (hf)" : " (open_clip)"); }

std::string case_name(const testing::TestParamInfo<ModelCase>& info) {
  return info.param.model.substr(0, info.param.model.find('-')) + info.param.model.substr(info.param.model.find('-') + 1) +
         (info.param.layout == WeightLayout::HuggingFace ? "_hf" : "_open_clip");
}

class ClipReference : public testing::TestWithParam<ModelCase> {};

TEST_P(ClipReference, EncodesReferenceInputsLikeTheOriginal) {
  const fs::path dir = test::clip_testdata() / GetParam().model;
  ClipOptions options;
  options.layout = GetParam().layout;
  ClipModel model = ClipModel::load(dir, options);
  const Reference ref(dir);

  const auto ids = ref.file.to_i64(ref.file.at("text.input_ids"));
  const int ctx = model.geometry().context_length;
  std::vector<std::vector<std::int32_t>> rows;
  for (std::size_t i = 0; i < ids.size(); i += ctx) rows.emplace_back(ids.begin() + i, ids.begin() + i + ctx);
  const TextEncoding text = model.encode_input_ids(rows);
  EXPECT_LT(relative_difference(text.pooled.data, ref.f32("text.pooled")), kTolerance);
  EXPECT_LT(relative_difference(text.embeds.data, ref.f32("text.embeds")), kTolerance);
  EXPECT_LT(relative_difference(normalize_rows(text.embeds).data, ref.f32("text.embeds_norm")), kTolerance);

  const ImageEncoding image = model.encode_pixels(ref.matrix("image.pixel_values"));
  EXPECT_LT(relative_difference(image.pooled.data, ref.f32("image.pooled")), kTolerance);
  EXPECT_LT(relative_difference(image.embeds.data, ref.f32("image.embeds")), kTolerance);
  EXPECT_LT(relative_difference(normalize_rows(image.embeds).data, ref.f32("image.embeds_norm")), kTolerance);

  const Matrix logits = clip_logits(image.embeds, text.embeds, model.logit_scale_exp());
  EXPECT_LT(relative_difference(logits.data, ref.f32("logits_per_image")), kTolerance);
  EXPECT_FLOAT_EQ(model.logit_scale(), ref.f32("logit_scale")[0]);
}

INSTANTIATE_TEST_SUITE_P(AllModels, ClipReference,
                         testing::Values(ModelCase{"tiny-a", WeightLayout::HuggingFace},
                                         ModelCase{"tiny-a", WeightLayout::OpenClip},
                                         ModelCase{"tiny-b", WeightLayout::HuggingFace},
                                         ModelCase{"tiny-b", WeightLayout::OpenClip},
                                         ModelCase{"tiny-d", WeightLayout::HuggingFace},
                                         ModelCase{"tiny-d", WeightLayout::OpenClip},
                                         ModelCase{"wide-1", WeightLayout::HuggingFace}),
                         case_name);

}  // namespace
}  // namespace fmloc
