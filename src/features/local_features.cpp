#include "features/local_features.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "fmloc/core.hpp"
#include "image/decode.hpp"
#include "image/preprocess.hpp"

namespace fmloc {
namespace {

// The extractor's settings other than the options, which the identity's "orb-v1" stands for (change
// them, change the name): OpenCV's ORB defaults, on a histogram-equalised image.
constexpr float kOrbScaleFactor = 1.2f;
constexpr int kOrbLevels = 8;
constexpr int kOrbBorder = 31;  // edgeThreshold = patchSize: no keypoint closer to the border
constexpr int kOrbFastThreshold = 20;
// RANSAC's iteration cap and confidence: 2000 samples of 4 matches find an all-inlier sample with
// 99.5% confidence down to an inlier ratio of 23%.
constexpr int kRansacIterations = 2000;
constexpr double kRansacConfidence = 0.995;

constexpr char kMagic[4] = {'F', 'M', 'L', 'F'};
constexpr std::uint32_t kFormatVersion = 1;
constexpr std::size_t kHeaderBytes = 4 + 4 * 4;  // magic, version, width, height, count
constexpr std::size_t kBytesPerKeypoint = 2 * sizeof(float) + kOrbDescriptorBytes;

void use_opencv_single_threaded() {
  static const bool done = [] {
    cv::setNumThreads(1);
    return true;
  }();
  (void)done;
}

// The shortest text that reads back as the same double, so that the identity is stable.
std::string shortest(double value) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, value).ptr;
  return std::string(buffer, end);
}

void check_options(const LocalFeatureOptions& options) {
  const auto fail = [](const std::string& what) { throw Error("local features: " + what); };
  if (options.max_keypoints < 1) fail("max_keypoints must be at least 1, not " + std::to_string(options.max_keypoints));
  if (options.image_side < 1) fail("image_side must be at least 1, not " + std::to_string(options.image_side));
  if (!(options.ratio > 0 && options.ratio <= 1)) fail("ratio must be in (0, 1], not " + shortest(options.ratio));
  if (!(options.ransac_threshold_px > 0 && std::isfinite(options.ransac_threshold_px)))
    fail("ransac_threshold_px must be positive, not " + shortest(options.ransac_threshold_px));
  if (options.min_inliers < 0) fail("min_inliers must not be negative, not " + std::to_string(options.min_inliers));
}

// The image as 8-bit gray; it may share the pixels of an L image.
cv::Mat gray_of(const Image& image) {
  if (!image.consistent()) throw std::invalid_argument("extract_local_features: inconsistent image buffers");
  auto* pixels = const_cast<std::uint8_t*>(image.pixels.data());  // only read
  cv::Mat gray;
  switch (image.mode) {
    case ColorMode::L: return cv::Mat(image.height, image.width, CV_8UC1, pixels);
    case ColorMode::LA: cv::extractChannel(cv::Mat(image.height, image.width, CV_8UC2, pixels), gray, 0); return gray;
    case ColorMode::RGB:
      cv::cvtColor(cv::Mat(image.height, image.width, CV_8UC3, pixels), gray, cv::COLOR_RGB2GRAY);
      return gray;
    case ColorMode::RGBA:
    case ColorMode::P:
    case ColorMode::CMYK: {
      Image rgb = to_rgb(image);
      cv::cvtColor(cv::Mat(rgb.height, rgb.width, CV_8UC3, rgb.pixels.data()), gray, cv::COLOR_RGB2GRAY);
      return gray;
    }
  }
  return gray;
}

// A query descriptor's nearest reference descriptor, its distance, and the second-nearest distance.
struct NearestTwo {
  int best, best_index, second;
};

// The Hamming distances of one query descriptor (q, four words) to the m reference descriptors
// (word k of reference j at wk[j], distances[j] scratch space), and each reference's nearest query
// so far updated with query i.
using HammingDistances = NearestTwo (*)(const std::array<std::uint64_t, 4>& q, const std::uint64_t* w0,
                                 const std::uint64_t* w1, const std::uint64_t* w2, const std::uint64_t* w3, int m,
                                 int i, int* distances, int* reference_best_distance, int* reference_best_query);

[[gnu::always_inline]] inline NearestTwo hamming_distances_of(const std::array<std::uint64_t, 4>& q, const std::uint64_t* w0,
                                                       const std::uint64_t* w1, const std::uint64_t* w2,
                                                       const std::uint64_t* w3, int m, int i, int* distances,
                                                       int* reference_best_distance, int* reference_best_query) {
  int best = std::numeric_limits<int>::max();
  for (int j = 0; j < m; ++j) {
    const int d = std::popcount(q[0] ^ w0[j]) + std::popcount(q[1] ^ w1[j]) + std::popcount(q[2] ^ w2[j]) +
                  std::popcount(q[3] ^ w3[j]);
    distances[j] = d;
    best = std::min(best, d);
    const bool nearer = d < reference_best_distance[j];
    reference_best_distance[j] = nearer ? d : reference_best_distance[j];
    reference_best_query[j] = nearer ? i : reference_best_query[j];
  }
  const int best_index = int(std::find(distances, distances + m, best) - distances);
  distances[best_index] = std::numeric_limits<int>::max();
  return {best, best_index, *std::min_element(distances, distances + m)};
}

// The same loop compiled for AVX-512's vector popcount, AVX2, the popcnt instruction and x86-64's
// baseline; a build may assume none of them, so the CPU's best is picked at run time. Integer
// arithmetic: every one gives the same answer.
#define FMLOC_HAMMING_FOR(name, isa)                                                                               \
  [[gnu::target(isa)]] NearestTwo name(const std::array<std::uint64_t, 4>& q, const std::uint64_t* w0,                \
                                   const std::uint64_t* w1, const std::uint64_t* w2, const std::uint64_t* w3, int m, \
                                   int i, int* d, int* best_d, int* best_q) {                                        \
    return hamming_distances_of(q, w0, w1, w2, w3, m, i, d, best_d, best_q);                                         \
  }
FMLOC_HAMMING_FOR(hamming_avx512, "avx512f,avx512bw,avx512vl,avx512vpopcntdq")
FMLOC_HAMMING_FOR(hamming_avx2, "avx2,bmi2,popcnt")
FMLOC_HAMMING_FOR(hamming_popcnt, "popcnt")
#undef FMLOC_HAMMING_FOR

HammingDistances pick_hamming_distances() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512vpopcntdq") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512vl"))
    return hamming_avx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt")) return hamming_avx2;
  if (__builtin_cpu_supports("popcnt")) return hamming_popcnt;
  return hamming_distances_of;
}

const HammingDistances hamming_distances = pick_hamming_distances();

std::uint64_t load_u64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

void check_consistent(const LocalFeatures& features) {
  if (features.points.size() % 2 != 0 ||
      features.descriptors.size() != std::size_t(features.size()) * kOrbDescriptorBytes)
    throw std::invalid_argument("local_feature_score: points and descriptors of different counts");
}

// Per-thread buffers of local_feature_score, reused from call to call.
struct ScoreScratch {
  std::vector<std::uint64_t> reference_words;
  std::vector<int> distances, reference_best_distance, reference_best_query;
  std::vector<int> query_best;
  std::vector<cv::Point2f> from, to;
  std::vector<std::uint8_t> inlier_mask;
};

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::uint32_t get_u32(std::string_view bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(static_cast<std::uint8_t>(bytes[at + i])) << (8 * i);
  return v;
}

}  // namespace

std::string local_feature_identity(const LocalFeatureOptions& options) {
  check_options(options);
  return "orb-v1 keypoints=" + std::to_string(options.max_keypoints) + " side=" + std::to_string(options.image_side) +
         " ratio=" + shortest(options.ratio) + " ransac=" + shortest(options.ransac_threshold_px) +
         " min-inliers=" + std::to_string(options.min_inliers) + " mutual=" + (options.mutual_check ? "1" : "0");
}

LocalFeatures extract_local_features(const Image& image, const LocalFeatureOptions& options) {
  check_options(options);
  use_opencv_single_threaded();
  const cv::Mat gray = gray_of(image);

  const double scale = double(options.image_side) / std::max(image.width, image.height);
  const int width = std::max(1, int(std::lround(image.width * scale)));
  const int height = std::max(1, int(std::lround(image.height * scale)));
  cv::Mat resized = gray;
  if (width != image.width || height != image.height)
    cv::resize(gray, resized, cv::Size(width, height), 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);

  LocalFeatures features;
  features.width = width;
  features.height = height;
  if (std::min(width, height) <= 2 * kOrbBorder) return features;  // no pixel is far enough from the border

  // Histogram equalisation makes FAST's fixed threshold relative to the image's contrast: dark,
  // flat and brightened copies of a scene then give about the same keypoints.
  cv::Mat equalized;
  cv::equalizeHist(resized, equalized);

  const cv::Ptr<cv::ORB> orb = cv::ORB::create(options.max_keypoints, kOrbScaleFactor, kOrbLevels, kOrbBorder, 0, 2,
                                               cv::ORB::HARRIS_SCORE, kOrbBorder, kOrbFastThreshold);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  orb->detectAndCompute(equalized, cv::noArray(), keypoints, descriptors);
  if (keypoints.empty()) return features;
  CV_Assert(descriptors.type() == CV_8UC1 && descriptors.cols == kOrbDescriptorBytes &&
            descriptors.rows == int(keypoints.size()) && descriptors.isContinuous());
  features.points.reserve(2 * keypoints.size());
  for (const cv::KeyPoint& keypoint : keypoints) {
    features.points.push_back(keypoint.pt.x);
    features.points.push_back(keypoint.pt.y);
  }
  features.descriptors.assign(descriptors.data, descriptors.data + descriptors.total());
  return features;
}

LocalFeatures extract_local_features(const std::filesystem::path& image_file, const LocalFeatureOptions& options) {
  return extract_local_features(decode_image_file(image_file), options);
}

namespace {

// The ratio-test (and mutual) matches of query to reference into scratch.from and scratch.to;
// false, leaving them unfinished, as soon as fewer than `needed` can remain.
bool collect_matches(const LocalFeatures& query, const LocalFeatures& reference, const LocalFeatureOptions& options,
                     int needed, ScoreScratch& scratch) {
  check_options(options);
  check_consistent(query);
  check_consistent(reference);
  const int n = query.size(), m = reference.size();
  if (n < needed || m < needed) return false;

  // The reference descriptors word by word (word k of keypoint j at words[k * m + j]), so that the
  // distances of one query descriptor to all of them are a vectorisable loop.
  scratch.reference_words.resize(4 * std::size_t(m));
  for (int j = 0; j < m; ++j)
    for (int k = 0; k < 4; ++k)
      scratch.reference_words[k * std::size_t(m) + j] =
          load_u64(reference.descriptors.data() + std::size_t(j) * kOrbDescriptorBytes + 8 * k);
  scratch.distances.resize(m);
  scratch.reference_best_distance.assign(m, std::numeric_limits<int>::max());
  scratch.reference_best_query.assign(m, -1);
  scratch.query_best.assign(n, -1);

  // For each query descriptor its nearest and second-nearest reference descriptor, and, on the
  // way, the nearest query descriptor of each reference one for the mutual check.
  const std::uint64_t* const w0 = scratch.reference_words.data();
  const std::uint64_t *const w1 = w0 + m, *const w2 = w1 + m, *const w3 = w2 + m;
  int* const distances = scratch.distances.data();
  int* const reference_best_distance = scratch.reference_best_distance.data();
  int* const reference_best_query = scratch.reference_best_query.data();
  int candidates = 0;
  for (int i = 0; i < n; ++i) {
    const std::uint8_t* q = query.descriptors.data() + std::size_t(i) * kOrbDescriptorBytes;
    const std::uint64_t q0 = load_u64(q), q1 = load_u64(q + 8), q2 = load_u64(q + 16), q3 = load_u64(q + 24);
    const NearestTwo nearest = hamming_distances({q0, q1, q2, q3}, w0, w1, w2, w3, m, i, distances,
                                                 reference_best_distance, reference_best_query);
    if (nearest.best < options.ratio * nearest.second) {
      scratch.query_best[i] = nearest.best_index;
      ++candidates;
    }
  }
  if (candidates < needed) return false;

  scratch.from.clear();
  scratch.to.clear();
  for (int i = 0; i < n; ++i) {
    const int j = scratch.query_best[i];
    if (j < 0 || (options.mutual_check && reference_best_query[j] != i)) continue;
    scratch.from.emplace_back(query.points[2 * i], query.points[2 * i + 1]);
    scratch.to.emplace_back(reference.points[2 * j], reference.points[2 * j + 1]);
  }
  return int(scratch.from.size()) >= needed;
}

}  // namespace

int local_feature_score(const LocalFeatures& query, const LocalFeatures& reference,
                        const LocalFeatureOptions& options) {
  use_opencv_single_threaded();
  const int needed = std::max(options.min_inliers, 4);  // a homography needs 4 matches
  thread_local ScoreScratch scratch;
  if (!collect_matches(query, reference, options, needed, scratch)) return 0;
  const cv::Mat homography = cv::findHomography(scratch.from, scratch.to, cv::USAC_DEFAULT, options.ransac_threshold_px,
                                                scratch.inlier_mask, kRansacIterations, kRansacConfidence);
  if (homography.empty()) return 0;
  const int inliers = int(std::count(scratch.inlier_mask.begin(), scratch.inlier_mask.end(), std::uint8_t(1)));
  return inliers < options.min_inliers ? 0 : inliers;
}

FeatureMatches match_local_features(const LocalFeatures& query, const LocalFeatures& reference,
                                    const LocalFeatureOptions& options) {
  thread_local ScoreScratch scratch;
  FeatureMatches matches;
  if (!collect_matches(query, reference, options, 1, scratch)) return matches;
  for (std::size_t k = 0; k < scratch.from.size(); ++k) {
    matches.query.push_back({scratch.from[k].x, scratch.from[k].y});
    matches.reference.push_back({scratch.to[k].x, scratch.to[k].y});
  }
  return matches;
}

std::string serialize_local_features(const LocalFeatures& features) {
  std::string out;
  out.reserve(kHeaderBytes + std::size_t(features.size()) * kBytesPerKeypoint);
  out.append(kMagic, sizeof kMagic);
  put_u32(out, kFormatVersion);
  put_u32(out, std::uint32_t(features.width));
  put_u32(out, std::uint32_t(features.height));
  put_u32(out, std::uint32_t(features.size()));
  for (const float value : features.points) put_u32(out, std::bit_cast<std::uint32_t>(value));
  out.append(reinterpret_cast<const char*>(features.descriptors.data()), features.descriptors.size());
  return out;
}

LocalFeatures parse_local_features(std::string_view bytes, const std::string& source) {
  const std::string where = source + ": local features: ";
  if (bytes.size() < kHeaderBytes)
    throw Error(where + "truncated header (" + std::to_string(bytes.size()) + " bytes)");
  if (bytes.substr(0, 4) != std::string_view(kMagic, 4)) throw Error(where + "bad magic, not FMLF");
  const std::uint32_t version = get_u32(bytes, 4);
  if (version != kFormatVersion) throw Error(where + "unsupported version " + std::to_string(version));
  const std::uint32_t width = get_u32(bytes, 8), height = get_u32(bytes, 12), count = get_u32(bytes, 16);
  constexpr std::uint32_t kMaxSide = std::numeric_limits<int>::max();
  if (width > kMaxSide || height > kMaxSide)
    throw Error(where + "image size " + std::to_string(width) + "x" + std::to_string(height) + " out of range");
  const std::uint64_t expected = kHeaderBytes + std::uint64_t(count) * kBytesPerKeypoint;
  if (bytes.size() != expected)
    throw Error(where + std::to_string(count) + " keypoints need " + std::to_string(expected) + " bytes, not " +
                std::to_string(bytes.size()));

  LocalFeatures features;
  features.width = int(width);
  features.height = int(height);
  features.points.resize(2 * std::size_t(count));
  for (std::size_t k = 0; k < features.points.size(); ++k) {
    const float value = std::bit_cast<float>(get_u32(bytes, kHeaderBytes + 4 * k));
    const float limit = k % 2 == 0 ? float(width) : float(height);
    if (!(value >= 0 && value <= limit))  // also rejects NaN
      throw Error(where + "keypoint " + std::to_string(k / 2) + " lies outside the " + std::to_string(width) + "x" +
                  std::to_string(height) + " image");
    features.points[k] = value;
  }
  const std::size_t descriptor_at = kHeaderBytes + features.points.size() * sizeof(float);
  const auto* descriptor_bytes = reinterpret_cast<const std::uint8_t*>(bytes.data() + descriptor_at);
  features.descriptors.assign(descriptor_bytes, descriptor_bytes + std::size_t(count) * kOrbDescriptorBytes);
  return features;
}

}  // namespace fmloc
