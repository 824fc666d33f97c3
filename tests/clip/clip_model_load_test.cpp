// Loading a model folder: every kind of broken or mismatched file fails with one message that names
// the file, the tensor or key, and what was expected.
#include <gtest/gtest.h>

#include <cstring>

#include <nlohmann/json.hpp>

#include "sim/random_model.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/core.hpp"
#include "io/safetensors.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

std::string load_error(const fs::path& dir, WeightLayout layout = WeightLayout::Auto) {
  try {
    ClipOptions options;
    options.layout = layout;
    ClipModel::load(dir, options);
  } catch (const Error& e) {
    return e.what();
  }
  return "(loaded)";
}

// A copy of tiny-a's HF files in which `edit` may change the tensors before they are written.
struct ModelCopy {
  test::TempDir dir;
  explicit ModelCopy(const std::function<void(const SafetensorsFile&, SafetensorsWriter&)>& edit) {
    const fs::path src = test::clip_testdata() / "tiny-a";
    for (const char* f : {"config.json", "preprocessor_config.json"}) test::copy_file(src / f, dir / f);
    const SafetensorsFile original(src / "model.safetensors");
    SafetensorsWriter writer;
    edit(original, writer);
    writer.write(dir / "model.safetensors");
  }
  fs::path path() const { return dir.path(); }
};

void copy_all_except(const SafetensorsFile& in, SafetensorsWriter& out, const std::string& skip = "") {
  for (const auto& t : in.tensors())
    if (t.name != skip) out.add(t.name, t.dtype, t.shape, {t.data, t.nbytes});
}

TEST(ClipModelLoad, AcceptsAnUnchangedCopy) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) { copy_all_except(in, out); });
  EXPECT_EQ(load_error(copy.path()), "(loaded)");
}

TEST(ClipModelLoad, MissingTensor) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) {
    copy_all_except(in, out, "text_model.encoder.layers.1.self_attn.k_proj.bias");
  });
  const std::string e = load_error(copy.path());
  EXPECT_NE(e.find("model.safetensors: tensor 'text_model.encoder.layers.1.self_attn.k_proj.bias' is missing"),
            std::string::npos) << e;
}

TEST(ClipModelLoad, WrongShape) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) {
    for (const auto& t : in.tensors()) {
      auto shape = t.shape;
      if (t.name == "visual_projection.weight") shape = {shape[1], shape[0]};
      out.add(t.name, t.dtype, shape, {t.data, t.nbytes});
    }
  });
  const std::string e = load_error(copy.path());
  EXPECT_NE(e.find("tensor 'visual_projection.weight' has shape [64, 32], expected [32, 64]"), std::string::npos) << e;
}

TEST(ClipModelLoad, WrongDtype) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) {
    for (const auto& t : in.tensors())
      out.add(t.name, t.name == "logit_scale" ? DType::I16 : t.dtype, t.shape, {t.data, t.nbytes});
  });
  const std::string e = load_error(copy.path());
  EXPECT_NE(e.find("tensor 'logit_scale' has dtype I16, expected F32, F16 or BF16"), std::string::npos) << e;
}

TEST(ClipModelLoad, UnknownTensorIsReportedButKnownBuffersAreAccepted) {
  const std::uint8_t bytes[8] = {};
  ModelCopy with_buffer([&](const SafetensorsFile& in, SafetensorsWriter& out) {
    copy_all_except(in, out);
    out.add("text_model.embeddings.position_ids", DType::I64, {1, 1}, bytes);
  });
  EXPECT_EQ(load_error(with_buffer.path()), "(loaded)");
  ModelCopy with_extra([&](const SafetensorsFile& in, SafetensorsWriter& out) {
    copy_all_except(in, out);
    out.add("text_model.encoder.layers.2.mlp.fc1.bias", DType::F32, {2}, bytes);
  });
  const std::string e = load_error(with_extra.path());
  EXPECT_NE(e.find("1 unexpected tensor 'text_model.encoder.layers.2.mlp.fc1.bias'"), std::string::npos) << e;
}

TEST(ClipModelLoad, ConfigThatDisagreesWithTheTensors) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) { copy_all_except(in, out); });
  auto config = nlohmann::json::parse(read_file(copy.path() / "config.json"));
  config["vision_config"]["num_hidden_layers"] = 3;
  write_file_atomic(copy.path() / "config.json", config.dump());
  std::string e = load_error(copy.path());
  EXPECT_NE(e.find("tensor 'vision_model.encoder.layers.2.layer_norm1.weight' is missing"), std::string::npos) << e;
  config["vision_config"]["num_hidden_layers"] = 2;
  config["vision_config"]["hidden_size"] = 128;
  write_file_atomic(copy.path() / "config.json", config.dump());
  e = load_error(copy.path());
  EXPECT_NE(e.find("has shape [64, 3, 16, 16], expected [128, 3, 16, 16]"), std::string::npos) << e;
}

TEST(ClipModelLoad, TruncatedAndEmptyWeightFiles) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) { copy_all_except(in, out); });
  const std::string bytes = read_file(copy.path() / "model.safetensors");
  write_file_atomic(copy.path() / "model.safetensors", bytes.substr(0, bytes.size() / 2));
  std::string e = load_error(copy.path());
  EXPECT_NE(e.find("model.safetensors"), std::string::npos) << e;
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  write_file_atomic(copy.path() / "model.safetensors", "");
  e = load_error(copy.path());
  EXPECT_NE(e.find("model.safetensors: not a safetensors file"), std::string::npos) << e;
}

TEST(ClipModelLoad, MissingFilesOfTheChosenLayout) {
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) { copy_all_except(in, out); });
  EXPECT_NE(load_error(copy.path(), WeightLayout::OpenClip).find("open_clip_config.json: missing"), std::string::npos);
  fs::remove(copy.path() / "config.json");
  EXPECT_NE(load_error(copy.path()).find("no CLIP model found"), std::string::npos);
}

TEST(ClipModelLoad, OpenClipFolderWithoutVocabularyUsesTheShippedBpe) {
  test::TempDir dir;
  const fs::path src = test::clip_testdata() / "tiny-d";
  for (const char* f : {"open_clip_config.json", "open_clip_model.safetensors"}) test::copy_file(src / f, dir / f);
  const ClipModel model = ClipModel::load(dir.path());
  EXPECT_EQ(model.info().layout, WeightLayout::OpenClip);
  EXPECT_NE(model.info().tokenizer_source.find("bpe_simple_vocab_16e6.txt.gz"), std::string::npos);
  EXPECT_EQ(model.geometry().vision.activation, Activation::Gelu);
  EXPECT_EQ(model.tokenize("a photo of a chair"), (std::vector<std::int32_t>{49406, 320, 1125, 539, 320, 4269, 49407}));
}

TEST(ClipModelLoad, Bf16WeightsLoad) {
  // tiny-a's weights rounded to BF16: the outputs move by the rounding (about 3 significant digits),
  // far less than a misread dtype would move them.
  ModelCopy copy([](const SafetensorsFile& in, SafetensorsWriter& out) {
    for (const auto& t : in.tensors()) {
      std::vector<std::uint16_t> bf16;
      for (float v : in.to_f32(t)) {
        std::uint32_t bits;
        std::memcpy(&bits, &v, 4);
        bf16.push_back(static_cast<std::uint16_t>((bits + 0x7fffu + ((bits >> 16) & 1u)) >> 16));
      }
      out.add(t.name, DType::BF16, t.shape, {reinterpret_cast<const std::uint8_t*>(bf16.data()), bf16.size() * 2});
    }
  });
  ClipModel model = ClipModel::load(copy.path());
  const SafetensorsFile ref(test::clip_testdata() / "tiny-a" / "reference.safetensors");
  const auto& pixels = ref.at("image.pixel_values");
  Matrix input(static_cast<int>(pixels.shape[0]), static_cast<int>(pixels.numel() / pixels.shape[0]));
  input.data = ref.to_f32(pixels);
  const Matrix embeds = normalize_rows(model.encode_pixels(std::move(input)).embeds);
  const auto expected = ref.to_f32(ref.at("image.embeds_norm"));
  double worst = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) worst = std::max(worst, std::abs(double(embeds.data[i]) - expected[i]));
  EXPECT_LT(worst, 0.05);
  EXPECT_GT(worst, 0.0);  // the weights did change
}

TEST(ClipModelLoad, RandomModelOfAnyGeometryLoads) {
  test::TempDir dir;
  ClipGeometry g = vit_b32_geometry();
  g.image_size = 48;
  g.patch_size = 16;
  g.vision = {24, 2, 3, 96, Activation::Gelu, 1e-5f};
  g.text = {16, 1, 2, 64, Activation::GeluTanh, 1e-5f};
  g.embed_dim = 8;
  write_random_clip_model(dir.path(), g, 1);
  ClipModel model = ClipModel::load(dir.path());
  EXPECT_EQ(model.geometry().vision.heads, 3);
  EXPECT_EQ(model.geometry().text.activation, Activation::GeluTanh);
  const TextEncoding text = model.encode_texts(std::vector<std::string>{"a", "b c d"});
  EXPECT_EQ(text.embeds.rows, 2);
  EXPECT_EQ(text.embeds.cols, 8);
}

}  // namespace
}  // namespace fmloc
