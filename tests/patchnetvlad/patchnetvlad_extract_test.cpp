// Patch-NetVLAD extraction against the official code's outputs (testdata/patchnetvlad, README
// sections 6 and 7): the preprocessing byte for byte, conv5_3, the pooling's steps, and every file
// feature_extract.py writes.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "image/decode.hpp"
#include "image/preprocess.hpp"
#include "image/resize.hpp"
#include "io/npy.hpp"
#include "io/torch_checkpoint.hpp"
#include "patchnetvlad/network.hpp"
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

// ---- The network and feature_extract.py's files ----------------------------------------------

const std::filesystem::path& checkpoint() {
  static const std::filesystem::path path = data() / "models/pnv_random_k16_WPCA128.pth.tar";
  return path;
}

PatchNetVladConfig config(const std::string& name) { return read_patchnetvlad_config(data() / "configs" / (name + ".ini")); }

std::string size_name(const PatchNetVladConfig& c) { return fmt::format("{}x{}", c.resize_width, c.resize_height); }

// Every image's features, extracted once per input size and shared by the tests: storage's 640x480
// with patch size 5 is performance's network and one of its patch sizes (2, 5, 8), so the
// performance run serves both.
const std::map<std::string, PatchNetVladFeatures>& features(const std::string& config_name) {
  static std::map<std::string, std::map<std::string, PatchNetVladFeatures>> cache;
  const std::string run = config_name == "storage" ? "performance" : config_name;
  auto [it, fresh] = cache.try_emplace(run);
  if (fresh) {
    const PatchNetVladExtractor extractor(checkpoint(), config(run));
    for (const std::string& name : kImages) it->second[name] = extractor.extract(ImageInput(image_file(name)));
  }
  return it->second;
}

// The patch features of `patch_size` among the run's patch sizes.
const std::vector<float>& patches(const std::string& config_name, const std::string& image, int patch_size) {
  const std::vector<int> sizes = config(config_name == "storage" ? "performance" : config_name).patch_sizes;
  const auto at = std::ranges::find(sizes, patch_size);
  if (at == sizes.end()) throw std::runtime_error("no patch size " + std::to_string(patch_size));
  return features(config_name).at(image).patches.at(std::size_t(at - sizes.begin()));
}

const char* const kLists[] = {"index", "query"};
std::vector<std::string> list_images(const std::string& list) {
  const auto begin = list == "index" ? std::begin(kImages) : std::begin(kImages) + 4;
  return {begin, list == "index" ? std::begin(kImages) + 4 : std::end(kImages)};
}

class PatchNetVladCase : public testing::TestWithParam<std::string> {};

// One test per case, so that each process (ctest runs every test in its own) extracts its images
// once: the global and patch features, then matching them (feature_match.py on what fmloc
// patchnetvlad extract writes) ranks every query's true match first, as the official run does on
// the official features.
TEST_P(PatchNetVladCase, FeaturesAndTheirMatchesAreTheOfficialOnes) {
  const PatchNetVladConfig c = config(GetParam());
  for (const std::string list : kLists) {
    std::vector<float> rows;
    for (const std::string& name : list_images(list)) {
      const std::vector<float>& g = features(GetParam()).at(name).global;
      ASSERT_EQ(g.size(), std::size_t(c.num_pcs));
      rows.insert(rows.end(), g.begin(), g.end());
    }
    EXPECT_TRUE(close_to(rows.data(), rows.size(), reference() / GetParam() / list / "globalfeats.npy", 1e-5));
  }
  for (const std::string list : kLists)
    for (const std::string& name : list_images(list))
      for (const int p : c.patch_sizes) {
        const std::vector<float>& got = patches(GetParam(), name, p);
        const std::filesystem::path want = reference() / GetParam() / list / fmt::format("patchfeats_psize{}_{}.npy", p, name);
        EXPECT_TRUE(close_to(got.data(), got.size(), want, 1e-4));
      }

  const test::TempDir tmp;
  std::map<std::string, std::vector<std::filesystem::path>> images;
  for (const char* list : kLists) {
    std::filesystem::create_directories(tmp / list);
    std::vector<float> global;
    for (const std::string& name : list_images(list)) {
      const PatchNetVladFeatures& f = features(GetParam()).at(name);
      global.insert(global.end(), f.global.begin(), f.global.end());
      for (const int p : c.patch_sizes) {
        const std::vector<float>& patch = patches(GetParam(), name, p);
        write_npy(tmp / list / fmt::format("patchfeats_psize{}_{}.npy", p, name), NpyDtype{'f', 4},
                  {std::uint64_t(c.num_pcs), patch.size() / c.num_pcs}, std::span<const float>(patch));
      }
      images[list].push_back(image_file(name));
    }
    write_npy(tmp / list / "globalfeats.npy", NpyDtype{'f', 4}, {images[list].size(), std::uint64_t(c.num_pcs)},
              std::span<const float>(global));
  }
  const std::vector<PatchNetVladQueryMatch> matches =
      match_patchnetvlad(c, images["query"], images["index"], tmp / "query", tmp / "index");
  const NpyFile ranking(reference() / GetParam() / "patchnetvlad_ranking.npy");
  const NpyFile candidates(reference() / GetParam() / "netvlad_candidates.npy");
  const std::size_t n = candidates.header().shape[1];
  ASSERT_EQ(matches.size(), 3u);
  for (std::size_t q = 0; q < matches.size(); ++q) {
    EXPECT_EQ(matches[q].netvlad.at(0), candidates.value(q * n)) << q;
    EXPECT_EQ(matches[q].reranked.at(0), ranking.value(q * n)) << q;
  }
}

INSTANTIATE_TEST_SUITE_P(Reference, PatchNetVladCase, testing::Values("performance", "speed", "storage"));

// The steps inside the network on the two images the official run recorded them for: conv5_3, the
// soft assignment, and the VLADs before WPCA (global, and the first 8 patches of each size).
TEST(PatchNetVladNetwork, StepsMatchTheOfficialCode) {
  const PatchNetVladWeights weights = patchnetvlad_weights(TorchCheckpoint(checkpoint()), checkpoint().string());
  Vgg16Encoder encoder(weights.encoder);
  for (const std::string case_name : {"performance", "speed"}) {
    const PatchNetVladConfig c = config(case_name);
    for (const std::string name : {"tokyo_db", "q_tokyo_crop"}) {
      const std::filesystem::path debug = reference() / "debug" / size_name(c) / name;
      PatchNetVladInput input;
      patchnetvlad_normalize(patchnetvlad_resized(decode_image_file(image_file(name)), c.resize_width, c.resize_height, name),
                             input);
      std::vector<float> conv5;
      encoder.run(input.chw.data(), input.width, input.height, conv5);
      EXPECT_TRUE(close_to(conv5.data(), conv5.size(), debug.string() + ".conv5_3.npy", 1e-5));
      const int w = Vgg16Encoder::output_size(input.width), h = Vgg16Encoder::output_size(input.height);
      VladPooling pooling;
      const VladOutputs& vlad = pooling.run(weights, conv5, w, h, c.patch_sizes, c.strides);
      EXPECT_TRUE(close_to(vlad.soft_assign.data(), vlad.soft_assign.size(), debug.string() + ".soft_assign.npy", 1e-5));
      EXPECT_TRUE(close_to(vlad.global.data(), vlad.global.size(), debug.string() + ".vlad_global_prepca.npy", 1e-5));
      for (std::size_t s = 0; s < c.patch_sizes.size(); ++s) {
        const std::size_t rows = std::size_t(weights.clusters) * weights.dim, count = vlad.local[s].size() / rows;
        ASSERT_EQ(count, std::size_t(patch_grid(h, c.patch_sizes[s], 1) * patch_grid(w, c.patch_sizes[s], 1)));
        std::vector<float> first8(rows * 8);
        for (std::size_t r = 0; r < rows; ++r)
          std::copy_n(&vlad.local[s][r * count], 8, &first8[r * 8]);
        EXPECT_TRUE(close_to(first8.data(), first8.size(),
                             debug.string() + fmt::format(".vlad_local_prepca_psize{}_first8.npy", c.patch_sizes[s]), 1e-4));
      }
    }
  }
}

// A small model with random weights: K = 2 clusters of C = 3 dimensions, 4 PCA outputs.
PatchNetVladWeights small_model() {
  PatchNetVladWeights w;
  w.clusters = 2, w.dim = 3, w.num_pcs = 4;
  w.centroids = {0.5f, -0.2f, 0.1f, -0.3f, 0.4f, 0.6f};
  w.assign = {1.0f, -2.0f, 0.5f, -1.5f, 0.7f, 2.0f};
  for (int i = 0; i < 24; ++i) w.wpca_weight.push_back(std::sin(1.7f * i));
  w.wpca_bias = {0.1f, -0.2f, 0.0f, 0.3f};
  return w;
}

// A patch that covers the whole map sums the same residuals as the global VLAD: after the
// normalisations the two are the same vector. A patch size larger than the map gives no patches.
TEST(PatchNetVladNetwork, APatchOfTheWholeMapIsTheGlobalVlad) {
  const PatchNetVladWeights w = small_model();
  const int width = 3, height = 3;
  std::vector<float> conv5(3 * width * height);
  for (std::size_t i = 0; i < conv5.size(); ++i) conv5[i] = std::cos(0.9f * float(i)) + 0.2f;
  VladPooling pooling;
  const VladOutputs v = pooling.run(w, conv5, width, height, {3, 4, 2}, {1, 1, 1});
  ASSERT_EQ(v.local.size(), 3u);
  ASSERT_EQ(v.local[0].size(), v.global.size());
  for (std::size_t i = 0; i < v.global.size(); ++i) EXPECT_NEAR(v.local[0][i], v.global[i], 1e-6) << i;
  EXPECT_TRUE(v.local[1].empty());
  EXPECT_EQ(v.local[2].size(), 6u * 4);  // 2 x 2 patches of size 2
  std::vector<float> y(4);
  wpca_project(w, v.global.data(), 1, y.data());
  EXPECT_NEAR(y[0] * y[0] + y[1] * y[1] + y[2] * y[2] + y[3] * y[3], 1.0, 1e-6);
  wpca_project(w, v.local[1].data(), 0, nullptr);  // no patches, nothing to project
  // A pooling that ran on a larger map before gives the same bits as a new one.
  std::vector<float> larger(3 * 5 * 4, 7.0f);
  VladPooling used;
  used.run(w, larger, 5, 4, {3, 4, 2}, {1, 1, 1});
  const VladOutputs again = used.run(w, conv5, width, height, {3, 4, 2}, {1, 1, 1});
  EXPECT_EQ(again.global, v.global);
  EXPECT_EQ(again.local, v.local);
  EXPECT_EQ(again.soft_assign, v.soft_assign);
}

// The checkpoint's PCA dimension is the configuration's num_pcs, or the extractor says which differ.
TEST(PatchNetVladExtract, RefusesACheckpointOfAnotherPcaDimension) {
  EXPECT_NE(test::error_of([] { PatchNetVladExtractor(checkpoint(), patchnetvlad_preset("performance")); })
                .find("WPCA.0.weight has 128 outputs, but the configuration's num_pcs is 4096"),
            std::string::npos);
}

// The command writes every file feature_extract.py writes, with the same names, shapes and values
// (the speed case's query list).
TEST(PatchNetVladExtractCli, WritesTheOfficialFiles) {
  const test::TempDir tmp;
  std::string list;
  for (const std::string& name : list_images("query")) list += image_file(name).string() + "\n";
  test::write_bytes(tmp / "query.txt", list);
  const auto r = test::run_cli({"patchnetvlad", "extract", "--checkpoint", checkpoint().string(), "--patchnetvlad-config",
                                (data() / "configs/speed.ini").string(), "--images", (tmp / "query.txt").string(), "--out",
                                (tmp / "out").string(), "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::filesystem::path want = reference() / "speed/query";
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(want)) {
    const NpyFile got(tmp / "out" / entry.path().filename());
    EXPECT_EQ(got.header().shape, NpyFile(entry.path()).header().shape) << entry.path().filename();
    EXPECT_TRUE(close_to(reinterpret_cast<const float*>(got.data()), got.header().elements(), entry.path(),
                         entry.path().filename() == "globalfeats.npy" ? 1e-5 : 1e-4));
    ++files;
  }
  EXPECT_EQ(files, 4u);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(tmp / "out"), {}), 4);
}

}  // namespace
}  // namespace fmloc
