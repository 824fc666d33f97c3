// The local-feature score's two costs, single-threaded, with the default options: extracting the
// features of one 614x480 photo (resized to 640x500), and scoring one pair, both for the photo
// against a crop of its centre (a right partner) and for two unrelated photos (most of a query's
// candidates). The photos are those of the tests: $FMLOC_SHARED_DIR/testdata/clip/images, else the
// shared folder beside the source tree.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "features/local_features.hpp"
#include "image/decode.hpp"
#include "image/resize.hpp"

namespace fmloc {
namespace {

std::filesystem::path photo(const std::string& name) {
  const char* shared = std::getenv("FMLOC_SHARED_DIR");
  const std::filesystem::path root =
      shared ? std::filesystem::path(shared) : std::filesystem::path(__FILE__).parent_path() / "../../shared";
  return root / "testdata/clip/images" / name;
}

void BM_ExtractLocalFeatures(benchmark::State& state) {
  const Image image = decode_image_file(photo("vpr_q1.jpg"));
  const LocalFeatureOptions options;
  int keypoints = 0;
  for (auto _ : state) {
    const LocalFeatures features = extract_local_features(image, options);
    keypoints = features.size();
    benchmark::DoNotOptimize(features.descriptors.data());
  }
  state.counters["keypoints"] = keypoints;
}
BENCHMARK(BM_ExtractLocalFeatures)->Unit(benchmark::kMillisecond);

void score_pair(benchmark::State& state, const Image& query_image, const Image& reference_image) {
  const LocalFeatureOptions options;
  const LocalFeatures query = extract_local_features(query_image, options);
  const LocalFeatures reference = extract_local_features(reference_image, options);
  int score = 0;
  for (auto _ : state) benchmark::DoNotOptimize(score = local_feature_score(query, reference, options));
  state.counters["keypoints"] = query.size() + reference.size();
  state.counters["inliers"] = score;
}

void BM_LocalFeatureScore_Crop(benchmark::State& state) {
  const Image street = decode_image_file(photo("vpr_q1.jpg"));
  const Image centre = crop(street, {street.width / 6, street.height / 6, street.width * 2 / 3, street.height * 2 / 3});
  score_pair(state, centre, street);
}
BENCHMARK(BM_LocalFeatureScore_Crop)->Unit(benchmark::kMicrosecond);

void BM_LocalFeatureScore_Unrelated(benchmark::State& state) {
  score_pair(state, decode_image_file(photo("vpr_q1.jpg")), decode_image_file(photo("vpr_q3_portrait.jpg")));
}
BENCHMARK(BM_LocalFeatureScore_Unrelated)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace fmloc
