#include <gtest/gtest.h>

#include <filesystem>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::error_of;
using test::TempDir;

const fs::path kOfficial = test::repo_data_dir().parent_path() / "tests/data/patchnetvlad_configs";

// The presets are the official files (tests/data/patchnetvlad_configs, unchanged from the repository).
TEST(PatchNetVladConfig, PresetsAreTheOfficialFiles) {
  for (const char* name : {"performance", "speed", "storage"}) {
    SCOPED_TRACE(name);
    EXPECT_EQ(read_patchnetvlad_config(kOfficial / (std::string(name) + ".ini")), patchnetvlad_preset(name));
    EXPECT_EQ(patchnetvlad_config(name), patchnetvlad_preset(name));
  }
  const PatchNetVladConfig performance = patchnetvlad_preset("performance");
  EXPECT_EQ(performance.num_pcs, 4096);
  EXPECT_EQ(performance.matcher, PatchMatcher::ransac);
  EXPECT_EQ(performance.patch_sizes, (std::vector<int>{2, 5, 8}));
  EXPECT_EQ(performance.patch_weights, (std::vector<double>{0.45, 0.15, 0.4}));
  EXPECT_EQ(performance.candidates(), 100);
  const PatchNetVladConfig speed = patchnetvlad_preset("speed"), storage = patchnetvlad_preset("storage");
  EXPECT_EQ(speed.num_pcs, 512);
  EXPECT_EQ(storage.num_pcs, 128);
  for (const PatchNetVladConfig* c : {&speed, &storage}) {
    EXPECT_EQ(c->matcher, PatchMatcher::spatial_approximator);
    EXPECT_EQ(c->patch_sizes, (std::vector<int>{5}));
    EXPECT_EQ(c->strides, (std::vector<int>{1}));
    EXPECT_EQ(c->patch_weights, (std::vector<double>{1}));
    EXPECT_EQ(c->resize_width, 640);
    EXPECT_EQ(c->match_resize_height, 480);
  }
  EXPECT_EQ(error_of([] { patchnetvlad_preset("fast"); }),
            "'fast' is not a Patch-NetVLAD preset (performance, speed or storage)");
  EXPECT_EQ(error_of([] { patchnetvlad_config("fast"); }),
            "--patchnetvlad-config 'fast' is neither a preset (performance, speed or storage) nor an .ini file");
}

// NetVLAD alone: no [feature_match], no patches.
TEST(PatchNetVladConfig, ReadsTheOfficialNetVladExtractFile) {
  const PatchNetVladConfig config = read_patchnetvlad_config(kOfficial / "netvlad_extract.ini");
  EXPECT_EQ(config.pooling, "netvlad");
  EXPECT_EQ(config.num_pcs, 512);
  EXPECT_EQ(config.resize_width, 640);
  EXPECT_EQ(config.match_resize_width, 640);
}

// The test data's copies: the official files with num_pcs 128 and, for speed, 400x300.
TEST(PatchNetVladConfig, ReadsTheTestDataCopies) {
  const fs::path folder = test::testdata("patchnetvlad") / "configs";
  PatchNetVladConfig performance = patchnetvlad_preset("performance");
  performance.num_pcs = 128;
  EXPECT_EQ(read_patchnetvlad_config(folder / "performance.ini"), performance);
  PatchNetVladConfig speed = patchnetvlad_preset("speed");
  speed.num_pcs = 128;
  speed.resize_width = speed.match_resize_width = 400;
  speed.resize_height = speed.match_resize_height = 300;
  EXPECT_EQ(read_patchnetvlad_config(folder / "speed.ini"), speed);
  EXPECT_EQ(patchnetvlad_config((folder / "storage.ini").string()), patchnetvlad_preset("storage"));
}

// Keys in any case, ':' or '=', values as int() and float() take them.
TEST(PatchNetVladConfig, ReadsKeysInAnyCaseAndSpacedLists) {
  const TempDir dir;
  test::write_bytes(dir / "c.ini",
                    "[feature_extract]\nimageResizeW: 320\nIMAGERESIZEH = 240\n"
                    "[feature_match]\nmatcher = RANSAC\nn_values_all = 1, 5 ,+20\nimageresizew = 320\n"
                    "imageresizeh = 240\npatchWeights2Use = 0.5, .25,1e-1\n"
                    "[global_params]\npooling = PatchNetVLAD\nnum_pcs = 256\npatch_sizes = 2 ,3, 4\nstrides = 1,1,2\n");
  const PatchNetVladConfig config = read_patchnetvlad_config(dir / "c.ini");
  EXPECT_EQ(config.resize_width, 320);
  EXPECT_EQ(config.match_resize_height, 240);
  EXPECT_EQ(config.recall_ns, (std::vector<int>{1, 5, 20}));
  EXPECT_EQ(config.candidates(), 20);
  EXPECT_EQ(config.patch_weights, (std::vector<double>{0.5, 0.25, 0.1}));
  EXPECT_EQ(config.pooling, "patchnetvlad");
  EXPECT_EQ(config.patch_sizes, (std::vector<int>{2, 3, 4}));
  EXPECT_EQ(config.strides, (std::vector<int>{1, 1, 2}));
}

TEST(PatchNetVladConfig, RefusesMissingKeysBadNumbersAndSizesThatDisagree) {
  const TempDir dir;
  const std::string official = read_file(kOfficial / "performance.ini");
  const auto error = [&](const std::string& from, const std::string& to) {
    std::string text = official;
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const fs::path file = dir / "c.ini";
    test::write_bytes(file, text);
    const std::string message = error_of([&] { read_patchnetvlad_config(file); });
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
    return message.substr(file.string().size() + 2);
  };
  EXPECT_EQ(error("num_pcs = 4096", "numpcs = 4096"), "[global_params] has no key 'num_pcs'");
  EXPECT_EQ(error("num_pcs = 4096", "num_pcs = 4096 # PCA"),
            "[global_params] num_pcs = '4096 # PCA': '4096 # PCA' is not an integer");
  EXPECT_EQ(error("num_pcs = 4096", "num_pcs = 1,2"), "[global_params] num_pcs = '1,2' is not one integer");
  EXPECT_EQ(error("0.45,0.15,0.4", "0.45,,0.4"), "[feature_match] patchweights2use = '0.45,,0.4': '' is not a finite number");
  EXPECT_EQ(error("0.45,0.15,0.4", "0.45,nan,0.4"),
            "[feature_match] patchweights2use = '0.45,nan,0.4': 'nan' is not a finite number");
  EXPECT_EQ(error("matcher = RANSAC", "matcher = ransac"),
            "[feature_match] matcher: 'ransac' is not a Patch-NetVLAD matcher (RANSAC or spatialApproximator)");
  EXPECT_EQ(error("strides = 1,1,1", "strides = 1,1"),
            "PatchNetVladConfig::patch_sizes, strides and patch_weights have 3, 2 and 3 values: one each per patch size");
  EXPECT_EQ(error("imageresizew = 640\nimageresizeh = 480\npatch", "imageresizew = 400\nimageresizeh = 300\npatch"),
            "PatchNetVladConfig::match_resize_width/height 400x300 differ from resize_width/height 640x480: the "
            "keypoints would not be the features' ([feature_match] and [feature_extract] imageresizew/h must agree)");
  EXPECT_EQ(error("num_pcs = 4096", "num_pcs = 0"),
            "PatchNetVladConfig::num_pcs is 0, not 1 to 65536 (the official feature_extract.py needs the WPCA layer)");
  EXPECT_EQ(error("patch_sizes = 2,5,8", "patch_sizes = 2,5,31"),
            "PatchNetVladConfig::patch_sizes has 31, not 1 to 30 (the 40x30 cells of a 640x480 image)");
  EXPECT_EQ(error("pooling = patchnetvlad", "pooling = max"), "PatchNetVladConfig::pooling is 'max', not patchnetvlad or netvlad");
  EXPECT_EQ(error("imageresizeh = 480\n\n[feature_match]", "imageresizeh = 0\n\n[feature_match]"),
            "PatchNetVladConfig::resize_width and resize_height are 640 and 0: both 0 keep the images' sizes, or neither");
}

}  // namespace
}  // namespace fmloc
