// The public API (include/fmloc/fmloc.hpp): what a robot program calls.
#include "fmloc/fmloc.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

class Api : public testing::Test {
 protected:
  void SetUp() override {
    const fs::path images = test::clip_testdata() / "images";
    fs::create_directories(dir_ / "ref");
    for (const char* image : {"pillow_flower.jpg", "pillow_hopper.jpg", "vpr_q1.jpg"})
      test::copy_file(images / image, dir_ / "ref" / image);
    test::write_bytes(dir_ / "ref" / "poses.csv",
                      "image,tx,ty,tz,qx,qy,qz,qw\npillow_flower.jpg,0,0,0,0,0,0,1\npillow_hopper.jpg,1,0,0,0,0,0,1\n"
                      "vpr_q1.jpg,2,0,0,0,0,0,1\n");
    int calls = 0;
    build_map(dir_ / "ref", map_file(), {.model = (test::clip_testdata() / "tiny-a").string(),
                                         .on_progress = [&](int done, int total) {
                                           ++calls;
                                           EXPECT_LE(done, total);
                                         }});
    EXPECT_GE(calls, 1);
  }
  fs::path map_file() const { return dir_ / "map.fmloc"; }
  fs::path query() const { return test::clip_testdata() / "images" / "pillow_hopper_gray.jpg"; }

  test::TempDir dir_;
};

TEST_F(Api, BuildsOpensAndLocalizes) {
  const Map map = Map::open(map_file());
  EXPECT_EQ(map.size(), 3u);
  EXPECT_EQ(map.labels().size(), 112u);
  const Localizer localizer(map, {.top_n = 2});
  const Localization where = localizer.localize(query());
  ASSERT_TRUE(where.known());
  ASSERT_EQ(where.matches.size(), 2u);
  EXPECT_EQ(where.matches[0].reference, "pillow_hopper.jpg");
  ASSERT_TRUE(where.matches[0].pose);
  EXPECT_EQ(where.matches[0].pose->t[0], 1.0);
  EXPECT_EQ(where.objects.size(), 5u);
  EXPECT_FALSE(where.room.empty());
  EXPECT_DOUBLE_EQ(where.matches[0].score, where.matches[0].object_score + where.matches[0].room_score);
  EXPECT_FALSE(Localizer(map, {.min_score = 1e9}).localize(query()).known());
}

TEST_F(Api, OneLocalizerServesSeveralThreads) {
  const Map map = Map::open(map_file());
  const Localizer localizer(map);
  const Localization expected = localizer.localize(query());
  std::vector<std::thread> threads;
  std::vector<Localization> results(4);
  for (std::size_t t = 0; t < results.size(); ++t)
    threads.emplace_back([&, t] { results[t] = localizer.localize(query()); });
  for (std::thread& t : threads) t.join();
  for (const Localization& r : results) {
    ASSERT_EQ(r.matches.size(), 1u);
    EXPECT_EQ(r.matches[0].reference, expected.matches[0].reference);
    EXPECT_EQ(r.matches[0].score, expected.matches[0].score);
  }
}

TEST_F(Api, LocalAndJointModesVerifyKeypoints) {
  const Map map = Map::open(map_file());
  const Localizer local(map, {.top_n = 3, .mode = MatchMode::Local});
  const Localization where = local.localize(query());  // the gray copy of pillow_hopper.jpg
  ASSERT_EQ(where.matches.size(), 3u);
  EXPECT_EQ(where.matches[0].reference, "pillow_hopper.jpg");
  EXPECT_GT(where.matches[0].score, 100);  // RANSAC inliers
  EXPECT_EQ(where.matches[1].score, 0);    // other photographs: below the chance-inlier floor

  // Joint, online: the first image is normalized by its own best local match, which then stays
  // the normalizer; the rule takes the semantic or the local best match.
  const Localizer joint(map, {.mode = MatchMode::Joint});
  const Localizer semantic(map);
  for (const fs::path& image : {query(), test::clip_testdata() / "images" / "pillow_flower.jpg"}) {
    const Localization j = joint.localize(image);
    ASSERT_EQ(j.matches.size(), 1u);
    const std::string& chosen = j.matches[0].reference;
    EXPECT_TRUE(chosen == semantic.localize(image).matches[0].reference ||
                chosen == local.localize(image).matches[0].reference)
        << chosen;
  }
  // hopper gray: S_pat(hopper) / S_pat(hopper) = 1 added to its S_sem.
  const Localization first = Localizer(map, {.mode = MatchMode::Joint}).localize(query());
  EXPECT_EQ(first.matches[0].reference, "pillow_hopper.jpg");
  EXPECT_DOUBLE_EQ(first.matches[0].score, first.matches[0].object_score + first.matches[0].room_score + 1);

  const Localization global = Localizer(map, {.mode = MatchMode::ClipGlobal}).localize(query());
  ASSERT_EQ(global.matches.size(), 1u);
  EXPECT_LE(global.matches[0].score, 1.0);
}

TEST_F(Api, ErrorsNameTheProblem) {
  EXPECT_NE(test::error_of([&] { Map::open(dir_ / "missing.fmloc"); }).find("missing.fmloc"), std::string::npos);
  const Map map = Map::open(map_file());
  EXPECT_NE(test::error_of([&] { Localizer(map, {.landmarks = {"unicorn"}}); }).find("unicorn"), std::string::npos);
  const Localizer localizer(map);
  EXPECT_NE(test::error_of([&] { localizer.localize(dir_ / "nothing.jpg"); }).find("nothing.jpg"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
