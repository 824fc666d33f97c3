// Serialized local features (features/local_features.hpp), as a map stores them: features that
// parse must serialize back to the same bytes, and scoring them (matching and RANSAC on keypoints
// and descriptors from the file) must work.
#include "features/local_features.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  const std::string_view bytes = fuzz::as_text(data, size);
  return fuzz::run([&] {
    const LocalFeatures features = parse_local_features(bytes, "input");
    FUZZ_CHECK(serialize_local_features(features) == bytes);
    FUZZ_CHECK(features.descriptors.size() == static_cast<std::size_t>(features.size()) * kOrbDescriptorBytes);
    const LocalFeatureOptions options;
    const int score = local_feature_score(features, features, options);
    FUZZ_CHECK(score >= 0 && score <= features.size());
  });
}
