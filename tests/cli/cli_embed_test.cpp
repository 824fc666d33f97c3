// End-to-end tests of `fmloc embed` and `fmloc tokenize`: the real executable on the reference
// models, its output compared with the outputs of the original implementation.
#include <gtest/gtest.h>

#include <map>

#include <nlohmann/json.hpp>

#include "fmloc/core.hpp"
#include "io/safetensors.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

double relative_difference(const SafetensorsFile& a, const SafetensorsFile& b, const std::string& name) {
  const auto x = a.to_f32(a.at(name)), y = b.to_f32(b.at(name));
  EXPECT_EQ(a.at(name).shape, b.at(name).shape) << name;
  if (x.size() != y.size()) return 1e9;
  double worst = 0, scale = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    worst = std::max(worst, std::abs(double(x[i]) - y[i]));
    scale = std::max(scale, std::abs(double(y[i])));
  }
  return worst / scale;
}

class CliEmbed : public testing::TestWithParam<std::string> {};

TEST_P(CliEmbed, WritesTheReferenceTensors) {
  const fs::path dir = test::clip_testdata() / GetParam();
  const auto meta = nlohmann::json::parse(read_file(dir / "reference.json"));
  test::TempDir tmp;
  std::vector<std::string> args = {"embed", "--model", dir.string(), "--out", (tmp / "out.safetensors").string()};
  for (const auto& t : meta["texts"]) args.push_back("--text=" + t["text"].get<std::string>());
  for (const auto& i : meta["images"]) args.push_back("--image=" + (dir / i["file"].get<std::string>()).string());
  const auto result = run_cli(args);
  ASSERT_EQ(result.exit_code, 0) << result.err;

  const SafetensorsFile out(tmp / "out.safetensors"), ref(dir / "reference.safetensors");
  EXPECT_EQ(out.to_i64(out.at("text.input_ids")), ref.to_i64(ref.at("text.input_ids")));
  EXPECT_EQ(out.at("text.input_ids").shape, ref.at("text.input_ids").shape);
  // JPEG and PNG are decoded exactly as Pillow does, so the model input is bit-identical.
  EXPECT_EQ(out.to_f32(out.at("image.pixel_values")), ref.to_f32(ref.at("image.pixel_values")));
  for (const char* name : {"text.pooled", "text.embeds", "text.embeds_norm", "image.pooled", "image.embeds",
                           "image.embeds_norm", "logits_per_image", "logits_per_text", "logit_scale_exp"})
    EXPECT_LT(relative_difference(out, ref, name), 2e-4) << name;
}

INSTANTIATE_TEST_SUITE_P(AllModels, CliEmbed, testing::Values("tiny-a", "tiny-b", "tiny-d", "wide-1"),
                         [](const auto& info) { return info.param.substr(0, 4) + info.param.substr(5); });

TEST(CliEmbed, TextsOnlyAndImagesOnly) {
  const fs::path dir = test::clip_testdata() / "tiny-a";
  test::TempDir tmp;
  auto r = run_cli({"embed", "--model", dir.string(), "--text", "a photo of a cat", "--out", (tmp / "t.safetensors").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const SafetensorsFile t(tmp / "t.safetensors");
  EXPECT_NE(t.find("text.embeds"), nullptr);
  EXPECT_EQ(t.find("image.embeds"), nullptr);
  EXPECT_EQ(t.find("logits_per_image"), nullptr);

  r = run_cli({"embed", "--model", dir.string(), "--image", (test::clip_testdata() / "images" / "pillow_hopper.jpg").string(),
               "--out", (tmp / "i.safetensors").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const SafetensorsFile i(tmp / "i.safetensors");
  EXPECT_EQ(i.at("image.pixel_values").shape, (std::vector<std::int64_t>{1, 3, 64, 64}));
}

TEST(CliEmbed, TextValuesAreTakenLiterally) {
  const fs::path dir = test::clip_testdata() / "tiny-a";
  test::TempDir tmp;
  const auto r = run_cli({"embed", "--model", dir.string(), "--text=", "--text=--", "--text", "-_- ^_^ :-)", "--text=--out",
                          "--out", (tmp / "t.safetensors").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const SafetensorsFile t(tmp / "t.safetensors");
  const auto ids = t.to_i64(t.at("text.input_ids"));
  ASSERT_EQ(ids.size(), 4u * 77);
  EXPECT_EQ(std::vector<std::int64_t>(ids.begin(), ids.begin() + 3), (std::vector<std::int64_t>{49406, 49407, 0}));
  EXPECT_NE(ids[77 + 1], 49407);  // "--" is a text with tokens of its own
}

TEST(CliEmbed, BadInputFailsWithAClearMessage) {
  const fs::path dir = test::clip_testdata() / "tiny-a";
  test::TempDir tmp;
  const std::string out = (tmp / "x.safetensors").string();
  test::write_bytes(tmp / "not-an-image.jpg", "hello");
  test::write_bytes(tmp / "empty.png", "");
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  } cases[] = {
      {{"embed", "--model", dir.string(), "--out", out}, "nothing to encode"},
      {{"embed", "--model", dir.string(), "--text", "x"}, "--out is required"},
      {{"embed", "--text", "x", "--out", out}, "--model is required"},
      {{"embed", "--model", (tmp / "nope").string(), "--text", "x", "--out", out}, "not a model directory"},
      {{"embed", "--model", tmp.path().string(), "--text", "x", "--out", out}, "no CLIP model found"},
      {{"embed", "--model", dir.string(), "--image", (tmp / "missing.jpg").string(), "--out", out}, "missing.jpg"},
      {{"embed", "--model", dir.string(), "--image", (tmp / "not-an-image.jpg").string(), "--out", out}, "not-an-image.jpg"},
      {{"embed", "--model", dir.string(), "--image", (tmp / "empty.png").string(), "--out", out}, "empty.png"},
      {{"embed", "--model", dir.string(), "--text", "x", "--out", out, "--threads", "two"}, "--threads"},
      {{"embed", "--model", dir.string(), "--text", "x", "--out", out, "--layout", "onnx"}, "--layout"},
      {{"embed", "--model", dir.string(), "--txt", "x", "--out", out}, "unknown option --txt"},
      {{"embed", "--model", dir.string(), "--text"}, "--text needs a value"},
      {{"embed", "--model", dir.string(), "--image", (test::clip_testdata() / "images" / "vpr_q1.jpg").string(),
        "--max-pixels", "10000", "--out", out},
       "vpr_q1.jpg"},
      {{"frobnicate"}, "unknown command"},
  };
  for (const auto& c : cases) {
    const auto r = run_cli(c.args);
    EXPECT_NE(r.exit_code, 0) << c.expect;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << "stderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
  }
  EXPECT_FALSE(fs::exists(out));  // nothing half-written
}

TEST(CliTokenize, PrintsTheReferenceIds) {
  const auto ref = nlohmann::json::parse(read_file(test::clip_testdata() / "tokenizer_reference.json"));
  std::vector<std::string> args = {"tokenize", "--model", (test::clip_testdata() / "tiny-a").string(), "--"};
  std::string expected;
  for (const auto& c : ref["cases"]) {
    args.push_back(c["text"].get<std::string>());
    expected += c["ids"].dump() + "\n";
  }
  const auto r = run_cli(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Compare as JSON, line by line.
  std::istringstream got(r.out), want(expected);
  std::string g, w;
  int lines = 0;
  while (std::getline(want, w)) {
    ASSERT_TRUE(std::getline(got, g)) << "missing line " << lines;
    EXPECT_EQ(nlohmann::json::parse(g), nlohmann::json::parse(w)) << ref["cases"][lines]["text"];
    ++lines;
  }
  EXPECT_EQ(lines, static_cast<int>(ref["cases"].size()));
  EXPECT_FALSE(std::getline(got, g));
}

TEST(CliTokenize, UsesTheShippedBpeWhenTheFolderHasNoVocabulary) {
  test::TempDir empty_model;
  const auto r = run_cli({"tokenize", "--model", empty_model.path().string(), "a photo of a chair"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "[49406, 320, 1125, 539, 320, 4269, 49407]\n");
}

TEST(CliBench, PrintsOneJsonLineWithTheDocumentedKeys) {
  const auto r = run_cli({"bench", "clip", "--json", "--threads", "1", "--runs", "1", "--image-size", "32",
                          "--patch-size", "16", "--vision-width", "32", "--vision-layers", "1", "--vision-heads", "2",
                          "--text-width", "32", "--text-layers", "1", "--text-heads", "2", "--embed-dim", "16"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"image_ms_b1", "images_per_s_b8", "text_ms_80", "threads", "gflops_b1", "gflops_b8"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["threads"], 1);
  EXPECT_GT(j["image_ms_b1"].get<double>(), 0);
}

TEST(CliBench, ProfilesEveryStageAtTheGivenBatch) {
  const auto r = run_cli({"bench", "clip", "--json", "--threads", "1", "--runs", "2", "--batch", "3", "--profile",
                          "--image-size", "32", "--patch-size", "16", "--vision-width", "32", "--vision-layers", "2",
                          "--vision-heads", "2", "--text-width", "32", "--text-layers", "1", "--text-heads", "2",
                          "--embed-dim", "16"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["batch"], 3);
  EXPECT_TRUE(j.contains("images_per_s_b3"));
  EXPECT_FALSE(j.contains("images_per_s_b8"));
  // 3 images of 2x2 patches + the class token = 15 rows; the MLP is 4 x 32 wide.
  std::map<std::string, nlohmann::json> stages;
  for (const auto& row : j["profile"]["image_b3"]) stages[row["stage"]] = row;
  ASSERT_TRUE(stages.count("vision fc1 + activation 15x128x32")) << j["profile"]["image_b3"].dump();
  EXPECT_EQ(stages["vision fc1 + activation 15x128x32"]["calls_per_pass"], 2.0);  // one per layer
  EXPECT_GT(stages["vision fc1 + activation 15x128x32"]["gflops"].get<double>(), 0);
  EXPECT_EQ(stages["vision layer norm"]["calls_per_pass"], 5.0);  // ln_pre + 2 per layer
  EXPECT_TRUE(stages.count("vision attention"));
  EXPECT_TRUE(stages.count("vision patch embedding 12x32x768"));
  double share = 0;
  for (const auto& [name, row] : stages) share += row["share"].get<double>();
  EXPECT_NEAR(share, 1.0, 1e-9);
  EXPECT_FALSE(j["profile"]["text_80"].empty());
  EXPECT_FALSE(j["profile"]["image_b1"].empty());
}

TEST(CliBench, RefusesABatchAboveTheLimit) {
  const auto r = run_cli({"bench", "clip", "--batch", "5000"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--batch"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace fmloc
