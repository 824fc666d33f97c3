#include "features/local_features.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "fmloc/core.hpp"
#include "image/decode.hpp"
#include "image/preprocess.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::error_of;

std::filesystem::path photo_file(const std::string& name) { return test::clip_testdata() / "images" / name; }

// The photographs of the reference data and the scene each shows. The three hopper files are one
// photograph (RGB, gray and palette), so one scene. derived_crop_235x224 is cut from the VPR toy
// dataset's db2.jpg, its database photo of the building front vpr_q1 (q1.jpg) shows: the same
// scene, though from a viewpoint too far for ORB (the two originals share no inliers).
// pillow_transparent_rgba is rendered dice, not a photograph, but a fair distractor.
// derived_tiny_q4_41x24 is left out: at 41x24 pixels it has no texture for local features.
struct Photo {
  const char* file;
  int scene;
};
constexpr Photo kPhotos[] = {
    {"vpr_q1.jpg", 0},          {"derived_crop_235x224.png", 0},   {"vpr_q3_portrait.jpg", 1},
    {"pillow_flower.jpg", 2},   {"pillow_dogs_progressive.jpg", 3}, {"pillow_hopper.jpg", 4},
    {"pillow_hopper_gray.jpg", 4}, {"pillow_hopper_palette.png", 4}, {"pillow_transparent_rgba.png", 5},
};

// A crop of `fraction` of each side at a position given as fractions of the slack, rotated by
// `degrees` about the crop's centre, its brightness scaled by `gain`.
struct Transform {
  double fraction, left, top, degrees, gain;
};

// The transform applied with cv::warpAffine (bilinear); whatever the rotation brings in from
// outside the photo is black. Gray photos stay gray, the rest become RGB.
Image transformed(const Image& photo, const Transform& t) {
  Image source = photo.mode == ColorMode::L ? photo : to_rgb(photo);
  const cv::Mat in(source.height, source.width, source.mode == ColorMode::L ? CV_8UC1 : CV_8UC3,
                   source.pixels.data());
  const int width = int(std::lround(t.fraction * source.width));
  const int height = int(std::lround(t.fraction * source.height));
  // The map from an output pixel to the photo, about the crop's centre (OpenCV's pixel centres are
  // at integer coordinates).
  const double centre_x = t.left * (source.width - width) + (width - 1) / 2.0;
  const double centre_y = t.top * (source.height - height) + (height - 1) / 2.0;
  const double angle = t.degrees * std::numbers::pi / 180, cosine = std::cos(angle), sine = std::sin(angle);
  const double half_w = (width - 1) / 2.0, half_h = (height - 1) / 2.0;
  const cv::Matx23d to_photo(cosine, -sine, centre_x - cosine * half_w + sine * half_h,  //
                             sine, cosine, centre_y - sine * half_w - cosine * half_h);
  cv::Mat warped;
  cv::warpAffine(in, warped, to_photo, cv::Size(width, height), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar::all(0));
  warped.convertTo(warped, -1, t.gain);  // rounds and saturates
  Image out{width, height, source.mode, {}, {}};
  out.pixels.assign(warped.data, warped.data + warped.total() * warped.elemSize());
  return out;
}

constexpr int kTransformsPerPhoto = 4;

// Right-partner search as the issue defines it: the query is a transform of one photo; the
// gallery holds every photo's original and every transform of the photos of other scenes; the
// query is right when its best-scoring gallery entry shows its scene.
TEST(LocalFeatures, FindsTheRightPartnerOfTransformedPhotos) {
  const LocalFeatureOptions options;
  struct Entry {
    int photo;
    LocalFeatures features;
  };
  std::vector<Entry> originals, transforms;
  std::mt19937 random(20230611);
  std::uniform_real_distribution<double> fraction(0.6, 0.9), position(0, 1), degrees(-10, 10), gain(0.7, 1.3);
  for (int p = 0; p < int(std::size(kPhotos)); ++p) {
    const Image photo = decode_image_file(photo_file(kPhotos[p].file));
    originals.push_back({p, extract_local_features(photo, options)});
    for (int k = 0; k < kTransformsPerPhoto; ++k) {
      const Transform t{fraction(random), position(random), position(random), degrees(random), gain(random)};
      transforms.push_back({p, extract_local_features(transformed(photo, t), options)});
    }
  }

  const int queries = int(transforms.size());
  std::vector<int> right(queries, 0);
  std::vector<std::string> misses(queries);
#pragma omp parallel for schedule(dynamic)
  for (int q = 0; q < queries; ++q) {
    const int scene = kPhotos[transforms[q].photo].scene;
    int best_score = -1, best_scene = -1;
    std::string best_name;
    const auto consider = [&](const Entry& entry, const std::string& name) {
      const int score = local_feature_score(transforms[q].features, entry.features, options);
      if (score > best_score) {
        best_score = score;
        best_scene = kPhotos[entry.photo].scene;
        best_name = name;
      }
    };
    for (const Entry& original : originals) consider(original, kPhotos[original.photo].file);
    for (const Entry& other : transforms)
      if (kPhotos[other.photo].scene != scene)
        consider(other, std::string("a transform of ") + kPhotos[other.photo].file);
    right[q] = best_scene == scene && best_score > 0;
    if (!right[q])
      misses[q] = std::string(kPhotos[transforms[q].photo].file) + " transform " +
                  std::to_string(q % kTransformsPerPhoto) + ": best " + best_name + " (" +
                  std::to_string(best_score) + " inliers)";
  }
  for (const std::string& miss : misses)
    if (!miss.empty()) std::printf("local features: missed %s\n", miss.c_str());
  const int found = int(std::count(right.begin(), right.end(), 1));
  const double rate = 100.0 * found / queries;
  std::printf("local features: right partner for %d of %d queries (%.1f%%)\n", found, queries, rate);
  EXPECT_GE(rate, 90.0);
}

LocalFeatures flower_features(const LocalFeatureOptions& options = {}) {
  return extract_local_features(photo_file("pillow_flower.jpg"), options);
}

TEST(LocalFeatures, ResizesSoTheLongerSideIsImageSide) {
  const LocalFeatures flower = flower_features();  // 480x360
  EXPECT_EQ(flower.width, 640);
  EXPECT_EQ(flower.height, 480);
  EXPECT_GT(flower.size(), 500);
  EXPECT_LE(flower.size(), 1000);
  EXPECT_EQ(flower.descriptors.size(), std::size_t(flower.size()) * kOrbDescriptorBytes);
  for (int k = 0; k < flower.size(); ++k) {
    EXPECT_TRUE(flower.points[2 * k] >= 0 && flower.points[2 * k] < flower.width);
    EXPECT_TRUE(flower.points[2 * k + 1] >= 0 && flower.points[2 * k + 1] < flower.height);
  }
  const LocalFeatures portrait =
      extract_local_features(photo_file("vpr_q3_portrait.jpg"), {.max_keypoints = 300, .image_side = 320});
  EXPECT_EQ(portrait.width, 200);  // 480x768
  EXPECT_EQ(portrait.height, 320);
  EXPECT_LE(portrait.size(), 300);
}

TEST(LocalFeatures, EveryColorModeIsSeenInGray) {
  const LocalFeatureOptions options;
  const Image rgb = decode_image_file(photo_file("pillow_hopper.jpg"));
  ASSERT_EQ(rgb.mode, ColorMode::RGB);
  const LocalFeatures from_rgb = extract_local_features(rgb, options);
  EXPECT_GT(from_rgb.size(), 100);

  // RGBA drops alpha; CMYK with K = 0 and C, M, Y = 255 - R, G, B is the same picture.
  Image rgba{rgb.width, rgb.height, ColorMode::RGBA, {}, {}}, cmyk{rgb.width, rgb.height, ColorMode::CMYK, {}, {}};
  for (std::size_t i = 0; i < rgb.pixels.size() / 3; ++i) {
    for (int c = 0; c < 3; ++c) {
      rgba.pixels.push_back(rgb.pixels[3 * i + c]);
      cmyk.pixels.push_back(std::uint8_t(255 - rgb.pixels[3 * i + c]));
    }
    rgba.pixels.push_back(std::uint8_t(i % 256));
    cmyk.pixels.push_back(0);
  }
  EXPECT_EQ(extract_local_features(rgba, options), from_rgb);
  EXPECT_EQ(extract_local_features(cmyk, options), from_rgb);

  // LA keeps the gray channel.
  const Image gray = decode_image_file(photo_file("pillow_hopper_gray.jpg"));
  ASSERT_EQ(gray.mode, ColorMode::L);
  Image gray_alpha{gray.width, gray.height, ColorMode::LA, {}, {}};
  for (const std::uint8_t value : gray.pixels) gray_alpha.pixels.insert(gray_alpha.pixels.end(), {value, 7});
  const LocalFeatures from_gray = extract_local_features(gray, options);
  EXPECT_EQ(extract_local_features(gray_alpha, options), from_gray);

  // The gray and palette files are the same photograph: they match the RGB one.
  const Image palette = decode_image_file(photo_file("pillow_hopper_palette.png"));
  ASSERT_EQ(palette.mode, ColorMode::P);
  const LocalFeatures from_palette = extract_local_features(palette, options);
  const int gray_score = local_feature_score(from_gray, from_rgb, options);
  const int palette_score = local_feature_score(from_palette, from_rgb, options);
  std::printf("local features: hopper gray %d, palette %d inliers against RGB\n", gray_score, palette_score);
  EXPECT_GT(gray_score, 500);
  EXPECT_GT(palette_score, 100);
}

TEST(LocalFeatures, ImagesTooThinForOrbHaveNoKeypoints) {
  Image strip{2000, 40, ColorMode::L, std::vector<std::uint8_t>(2000 * 40), {}};
  for (std::size_t i = 0; i < strip.pixels.size(); ++i) strip.pixels[i] = std::uint8_t((i * 7919) % 251);
  const LocalFeatures features = extract_local_features(strip, {});
  EXPECT_EQ(features.width, 640);
  EXPECT_EQ(features.height, 13);
  EXPECT_EQ(features.size(), 0);
  EXPECT_EQ(local_feature_score(features, flower_features(), {}), 0);
  EXPECT_EQ(local_feature_score(flower_features(), features, {}), 0);
}

TEST(LocalFeatures, ScoresItselfHighAndOtherPhotosZero) {
  const LocalFeatureOptions options;
  const LocalFeatures flower = flower_features(options);
  const LocalFeatures dogs = extract_local_features(photo_file("pillow_dogs_progressive.jpg"), options);
  const LocalFeatures street = extract_local_features(photo_file("vpr_q1.jpg"), options);
  const int itself = local_feature_score(flower, flower, options);
  std::printf("local features: flower against itself %d inliers of %d keypoints\n", itself, flower.size());
  EXPECT_GT(itself, flower.size() / 2);
  EXPECT_EQ(local_feature_score(flower, dogs, options), 0);
  EXPECT_EQ(local_feature_score(street, flower, options), 0);

  // Without the floor, unrelated photos still agree on a few chance inliers, below the default.
  LocalFeatureOptions no_floor = options;
  no_floor.min_inliers = 0;
  const int chance = local_feature_score(flower, dogs, no_floor);
  std::printf("local features: flower against dogs %d chance inliers\n", chance);
  EXPECT_LT(chance, options.min_inliers);
  // Above the inlier count, even an image and itself score 0.
  LocalFeatureOptions high_floor = options;
  high_floor.min_inliers = flower.size() + 1;
  EXPECT_EQ(local_feature_score(flower, flower, high_floor), 0);
}

TEST(LocalFeatures, ScoresAreDeterministicAcrossCallsAndThreads) {
  const LocalFeatureOptions options;
  const Image street = decode_image_file(photo_file("vpr_q1.jpg"));
  const LocalFeatures original = extract_local_features(street, options);
  EXPECT_EQ(extract_local_features(street, options), original);
  const LocalFeatures crop = extract_local_features(transformed(street, {0.7, 0.3, 0.6, 6.0, 1.2}), options);
  const LocalFeatures other_crop = extract_local_features(transformed(street, {0.8, 0.9, 0.1, -8.0, 0.8}), options);

  const int first = local_feature_score(crop, original, options);
  EXPECT_GT(first, 0);
  const int other = local_feature_score(other_crop, original, options);  // RANSAC runs in between
  EXPECT_GT(other, 0);
  EXPECT_NE(other, first);
  EXPECT_EQ(local_feature_score(crop, original, options), first);
  // Two threads at once, one of them scoring another pair in between.
  int mismatches[2] = {0, 0};
  std::thread a([&] {
    for (int i = 0; i < 3; ++i) mismatches[0] += local_feature_score(crop, original, options) != first;
  });
  std::thread b([&] {
    for (int i = 0; i < 3; ++i) {
      mismatches[1] += local_feature_score(other_crop, original, options) != other;
      mismatches[1] += local_feature_score(crop, original, options) != first;
    }
  });
  a.join();
  b.join();
  EXPECT_EQ(mismatches[0], 0);
  EXPECT_EQ(mismatches[1], 0);

  // The other way round the matches and the RANSAC differ a little, the score hardly.
  const int reversed = local_feature_score(original, crop, options);
  std::printf("local features: crop against photo %d inliers, photo against crop %d\n", first, reversed);
  EXPECT_NEAR(reversed, first, 0.2 * first);
}

TEST(LocalFeatures, DegenerateGeometryScoresZero) {
  // Distinct descriptors, so every keypoint matches its copy, but all at one position: no
  // homography fits four coincident points.
  LocalFeatures features{640, 480, {}, {}};
  std::mt19937 random(5);
  for (int k = 0; k < 40; ++k) {
    features.points.insert(features.points.end(), {100.0f, 200.0f});
    for (int b = 0; b < kOrbDescriptorBytes; ++b) features.descriptors.push_back(std::uint8_t(random()));
  }
  EXPECT_EQ(local_feature_score(features, features, {}), 0);
}

TEST(LocalFeatures, IdentityNamesEveryOption) {
  const LocalFeatureOptions defaults;
  EXPECT_EQ(local_feature_identity(defaults),
            "orb-v1 keypoints=1000 side=640 ratio=0.8 ransac=5 min-inliers=15 mutual=1");
  const std::vector<LocalFeatureOptions> changed = {
      {.max_keypoints = 500}, {.image_side = 480}, {.ratio = 0.75}, {.ransac_threshold_px = 3.5},
      {.min_inliers = 10},    {.mutual_check = false},
  };
  std::vector<std::string> identities = {local_feature_identity(defaults)};
  for (const LocalFeatureOptions& options : changed) identities.push_back(local_feature_identity(options));
  std::sort(identities.begin(), identities.end());
  EXPECT_EQ(std::unique(identities.begin(), identities.end()), identities.end());
  EXPECT_EQ(local_feature_identity({.ratio = 0.75}),
            "orb-v1 keypoints=1000 side=640 ratio=0.75 ransac=5 min-inliers=15 mutual=1");
}

TEST(LocalFeatures, RejectsOptionsOutOfRange) {
  const Image tiny{64, 64, ColorMode::L, std::vector<std::uint8_t>(64 * 64), {}};
  const std::vector<LocalFeatureOptions> bad = {
      {.max_keypoints = 0}, {.image_side = 0}, {.ratio = 0}, {.ratio = 1.5}, {.ratio = std::nan("")},
      {.ransac_threshold_px = -1}, {.ransac_threshold_px = INFINITY}, {.min_inliers = -1},
  };
  for (const LocalFeatureOptions& options : bad) {
    EXPECT_NE(error_of([&] { local_feature_identity(options); }).find("local features: "), std::string::npos);
    EXPECT_NE(error_of([&] { extract_local_features(tiny, options); }), "(no error)");
    EXPECT_NE(error_of([&] { local_feature_score({}, {}, options); }), "(no error)");
  }
}

TEST(LocalFeatures, SerializationRoundTrips) {
  const LocalFeatures flower = flower_features();
  const std::string bytes = serialize_local_features(flower);
  EXPECT_EQ(bytes.size(), 20 + std::size_t(flower.size()) * 40);
  EXPECT_EQ(bytes.substr(0, 4), "FMLF");
  EXPECT_EQ(parse_local_features(bytes, "map.fmloc"), flower);
  const LocalFeatures empty{640, 13, {}, {}};
  EXPECT_EQ(parse_local_features(serialize_local_features(empty), "map.fmloc"), empty);
}

// The error for corrupt bytes: one line, starting with the source.
std::string parse_error(std::string_view bytes) {
  const std::string message = error_of([&] { parse_local_features(bytes, "maps/office.fmloc#7"); });
  EXPECT_EQ(message.rfind("maps/office.fmloc#7: ", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  return message;
}

void put_u32_at(std::string& bytes, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = char((value >> (8 * i)) & 0xff);
}

TEST(LocalFeatures, CorruptBytesGiveAnErrorNamingTheSource) {
  const LocalFeatures features{
      100, 80, {1.5f, 2.5f, 99.0f, 80.0f, 0.0f, 0.0f}, std::vector<std::uint8_t>(3 * kOrbDescriptorBytes, 0xa5)};
  const std::string bytes = serialize_local_features(features);
  ASSERT_EQ(bytes.size(), 20u + 3 * 40);
  for (const std::size_t length : {0, 3, 4, 19, 20, 21, 43, 44, 45, 139})
    EXPECT_NE(parse_error(bytes.substr(0, length)), "") << length;
  EXPECT_NE(parse_error(bytes + "x").find("need 140 bytes, not 141"), std::string::npos);

  std::string bad_magic = bytes;
  bad_magic[0] = 'G';
  EXPECT_NE(parse_error(bad_magic).find("bad magic"), std::string::npos);
  std::string bad_version = bytes;
  put_u32_at(bad_version, 4, 2);
  EXPECT_NE(parse_error(bad_version).find("version 2"), std::string::npos);
  for (const std::uint32_t count : {2u, 4u, 0xffffffffu}) {
    std::string wrong_count = bytes;
    put_u32_at(wrong_count, 16, count);
    EXPECT_NE(parse_error(wrong_count).find(std::to_string(count) + " keypoints need"), std::string::npos);
  }
  std::string huge_side = bytes;
  put_u32_at(huge_side, 8, 0x80000000u);
  EXPECT_NE(parse_error(huge_side).find("out of range"), std::string::npos);
  for (const float value : {-1.0f, 100.5f, std::nanf(""), INFINITY}) {
    std::string bad_point = bytes;
    put_u32_at(bad_point, 20 + 2 * 4, std::bit_cast<std::uint32_t>(value));  // keypoint 1's x
    EXPECT_NE(parse_error(bad_point).find("keypoint 1 lies outside the 100x80 image"), std::string::npos);
  }
  std::string narrower = bytes;
  put_u32_at(narrower, 12, 79);  // keypoint 1's y is 80
  EXPECT_NE(parse_error(narrower).find("keypoint 1 lies outside"), std::string::npos);
}

TEST(LocalFeatures, CorruptImageFileGivesAnErrorNamingIt) {
  const test::TempDir dir;
  const std::filesystem::path file = dir / "broken.jpg";
  test::write_bytes(file, std::string("\xff\xd8\xff\xe0 not really a jpeg", 23));
  const std::string message = error_of([&] { extract_local_features(file, {}); });
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
  const std::string missing = error_of([&] { extract_local_features(dir / "missing.png", {}); });
  EXPECT_NE(missing.find("missing.png"), std::string::npos) << missing;
}

}  // namespace
}  // namespace fmloc
