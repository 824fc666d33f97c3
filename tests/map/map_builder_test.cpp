// map/map_builder.hpp: the frames the prefetch thread prepares beside the encoder give the map the
// encoder and ORB give each frame on their own, and the profile accounts for the build.
#include "map/map_builder.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "descriptor/clip_scene_encoder.hpp"
#include "features/local_features.hpp"
#include "fmloc/fmloc.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

bool same_bits(const std::vector<float>& a, const float* b) { return std::memcmp(a.data(), b, a.size() * sizeof(float)) == 0; }

TEST(MapBuilder, PrefetchedFramesGiveWhatTheEncoderAndOrbGiveOnTheirOwn) {
  test::TempDir dir;
  const std::vector<std::string> images = {"pillow_flower.jpg", "pillow_hopper.jpg", "vpr_q1.jpg", "pillow_dogs_progressive.jpg",
                                           "pillow_hopper_palette.png"};
  fs::create_directories(dir / "ref");
  std::string poses = "image,tx,ty,tz,qx,qy,qz,qw\n";
  for (std::size_t i = 0; i < images.size(); ++i) {
    test::copy_file(test::clip_testdata() / "images" / images[i], dir / "ref" / images[i]);
    poses += images[i] + "," + std::to_string(i) + ",0,0,0,0,0,1\n";
  }
  test::write_bytes(dir / "ref" / "poses.csv", poses);
  const fs::path model = test::clip_testdata() / "tiny-a";
  const fs::path map = dir / "map.fmloc";
  const MapBuildSummary built = build_map(dir / "ref", map, {.model = model.string(), .engine = {.batch_size = 2}});
  ASSERT_EQ(built.encoded, 5);
  ASSERT_EQ(built.featured, 5);

  // The same frames encoded in the build's batches (2, 2, 1) without a prefetch thread.
  ClipSceneEncoder encoder(model, {.batch_size = 2});
  const Sequence sequence = read_sequence(dir / "ref", {});
  const MapStore store = MapStore::open(map, MapStore::Mode::ReadOnly);
  const std::vector<StoredFrame> frames = store.frames();
  const std::vector<std::optional<LocalFeatures>> features = store.local_features(local_feature_identity({}));
  ASSERT_EQ(frames.size(), images.size());
  for (int first = 0; first < 5; first += 2) {
    const std::vector<Frame> batch(sequence.frames.begin() + first,
                                   sequence.frames.begin() + std::min(first + 2, 5));
    const Matrix expected = encoder.encode_frames(image_inputs(batch));
    for (int i = 0; i < expected.rows; ++i) {
      const StoredFrame& stored = frames[first + i];
      ASSERT_TRUE(stored.description) << stored.frame.name;
      EXPECT_TRUE(same_bits(stored.description->image_embedding, expected.row(i))) << stored.frame.name;
      ASSERT_TRUE(features[first + i]) << stored.frame.name;
      EXPECT_EQ(*features[first + i], extract_local_features(batch[i].image, {})) << stored.frame.name;
    }
  }

  const MapBuildProfile& p = built.profile;
  EXPECT_EQ(p.steady_frames, 5);
  for (const double stage : {p.model_load_s, p.hashing_s, p.label_encoding_s, p.decode_s, p.preprocess_s,
                             p.local_features_s, p.encode_s, p.writing_s, p.steady_s})
    EXPECT_GT(stage, 0);
  EXPECT_LE(p.wait_s, p.steady_s);  // the encoder waits within the steady state
  EXPECT_LE(p.model_load_s + p.label_encoding_s + p.steady_s, p.total_s);
  EXPECT_GT(p.steady_images_per_s(), 0);

  // Run again, the map is complete: nothing is encoded, and there is no steady state to speak of.
  const MapBuildSummary again = build_map(dir / "ref", map, {.model = model.string(), .engine = {.batch_size = 2}});
  EXPECT_EQ(again.encoded, 0);
  EXPECT_EQ(again.profile.steady_frames, 0);
  EXPECT_EQ(again.profile.encode_s, 0);
}

}  // namespace
}  // namespace fmloc
