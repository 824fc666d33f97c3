#include "clip/model_config.hpp"

#include <gtest/gtest.h>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::TempDir;

using test::error_of;

TEST(ModelConfig, ReadsHuggingFaceConfigs) {
  const ClipGeometry a = read_hf_config(test::clip_testdata() / "tiny-a" / "config.json");
  EXPECT_EQ(a.image_size, 64);
  EXPECT_EQ(a.patch_size, 16);
  EXPECT_EQ(a.vision.width, 64);
  EXPECT_EQ(a.vision.heads, 4);
  EXPECT_EQ(a.vision.mlp_hidden, 256);
  EXPECT_EQ(a.text.layers, 2);
  EXPECT_EQ(a.embed_dim, 32);
  EXPECT_EQ(a.context_length, 77);
  EXPECT_EQ(a.vision.activation, Activation::QuickGelu);
  const ClipGeometry d = read_hf_config(test::clip_testdata() / "tiny-d" / "config.json");
  EXPECT_EQ(d.vision.activation, Activation::Gelu);
  EXPECT_EQ(d.text.activation, Activation::Gelu);
  EXPECT_EQ(d.text.heads, 2);
}

TEST(ModelConfig, MissingHuggingFaceKeysTakeTheLibraryDefaults) {
  TempDir dir;
  test::write_bytes(dir / "config.json", R"({"text_config": {}, "vision_config": {"patch_size": 16}})");
  const ClipGeometry g = read_hf_config(dir / "config.json");
  EXPECT_EQ(g.vision.width, 768);
  EXPECT_EQ(g.vision.heads, 12);
  EXPECT_EQ(g.vision.layers, 12);
  EXPECT_EQ(g.image_size, 224);
  EXPECT_EQ(g.patch_size, 16);
  EXPECT_EQ(g.text.width, 512);
  EXPECT_EQ(g.text.heads, 8);
  EXPECT_EQ(g.text.mlp_hidden, 2048);
  EXPECT_EQ(g.embed_dim, 512);
  EXPECT_EQ(g.vision.activation, Activation::QuickGelu);
}

TEST(ModelConfig, ReadsBothOpenClipLayouts) {
  const OpenClipConfig flat = read_open_clip_config(test::clip_testdata() / "tiny-b" / "open_clip_config.json");
  EXPECT_EQ(flat.geometry.vision.heads, 6);
  EXPECT_EQ(flat.geometry.text.heads, 4);
  EXPECT_EQ(flat.geometry.text.width, 48);
  EXPECT_EQ(flat.geometry.vision.activation, Activation::QuickGelu);
  EXPECT_FALSE(flat.normalization.has_value());

  const OpenClipConfig hub = read_open_clip_config(test::clip_testdata() / "tiny-d" / "open_clip_config.json");
  EXPECT_EQ(hub.geometry.vision.heads, 4);  // width 64 / head_width 16
  EXPECT_EQ(hub.geometry.vision.mlp_hidden, 256);
  EXPECT_EQ(hub.geometry.embed_dim, 16);
  EXPECT_EQ(hub.geometry.image_size, 48);
  EXPECT_EQ(hub.geometry.vision.activation, Activation::Gelu);  // quick_gelu absent means GELU
  ASSERT_TRUE(hub.normalization.has_value());
  EXPECT_FLOAT_EQ(hub.normalization->mean[0], 0.48145466f);
}

TEST(ModelConfig, DefaultNormalizationIsBitIdenticalToTheConfigFiles) {
  // CLIP's constants without a preprocessor_config.json, and the same values read from one, must
  // give the same float32 values (torch rounds decimal to double to float, as JSON parsing does).
  const ImageNormalization from_file = read_hf_preprocessor_config(test::clip_testdata() / "tiny-a" / "preprocessor_config.json", 64);
  const ImageNormalization defaults;
  EXPECT_EQ(from_file.mean, defaults.mean);
  EXPECT_EQ(from_file.std, defaults.std);
  const OpenClipConfig hub = read_open_clip_config(test::clip_testdata() / "tiny-d" / "open_clip_config.json");
  EXPECT_EQ(hub.normalization->mean, defaults.mean);
  EXPECT_EQ(hub.normalization->std, defaults.std);
}

TEST(ModelConfig, BadValuesAreErrorsNamingFileAndKey) {
  TempDir dir;
  struct Case {
    std::string json, expect;
  } cases[] = {
      {"{", "invalid JSON"},
      {R"({"vision_config": {}})", "text_config is missing"},
      {R"({"text_config": {"hidden_size": "big"}, "vision_config": {}})", "text_config.hidden_size must be a positive integer"},
      {R"({"text_config": {"num_attention_heads": 7}, "vision_config": {}})", "does not divide the width"},
      {R"({"text_config": {"hidden_act": "relu"}, "vision_config": {}})", "text_config.hidden_act = \"relu\" is not supported"},
      {R"({"text_config": {}, "vision_config": {"patch_size": 30}})", "does not divide image_size"},
      {R"({"model_type": "siglip", "text_config": {}, "vision_config": {}})", "not a CLIP model"},
  };
  for (const auto& c : cases) {
    test::write_bytes(dir / "config.json", c.json);
    const std::string message = error_of([&] { read_hf_config(dir / "config.json"); });
    EXPECT_NE(message.find(c.expect), std::string::npos) << message;
    EXPECT_NE(message.find("config.json"), std::string::npos) << message;
  }
  test::write_bytes(dir / "open_clip_config.json", R"({"vision_cfg": {}, "text_cfg": {}})");
  EXPECT_NE(error_of([&] { read_open_clip_config(dir / "open_clip_config.json"); }).find("embed_dim is missing and has no default"),
            std::string::npos);
  test::write_bytes(dir / "open_clip_config.json", R"({"embed_dim": 8, "vision_cfg": {}, "text_cfg": {"hf_model_name": "x"}})");
  EXPECT_NE(error_of([&] { read_open_clip_config(dir / "open_clip_config.json"); }).find("text_cfg.hf_model_name is not supported"),
            std::string::npos);
}

}  // namespace
}  // namespace fmloc
