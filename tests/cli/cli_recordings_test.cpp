// End-to-end tests of the recordings users bring: a TUM RGB-D recording with a gap in its ground
// truth (--skip-unposed), and a VPR database whose images lie in subfolders.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "localize/results_file.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

const char* const kPhotos[] = {"pillow_flower.jpg", "pillow_dogs_progressive.jpg", "vpr_q1.jpg", "vpr_q3_portrait.jpg",
                               "pillow_hopper.jpg"};

// A copy of a test photograph at `to`, its folders made.
void place(const char* photo, const fs::path& to) {
  fs::create_directories(to.parent_path());
  test::copy_file(test::clip_testdata() / "images" / photo, to);
}

std::size_t occurrences(const std::string& text, const std::string& part) {
  std::size_t count = 0;
  for (std::size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++count;
  return count;
}

std::vector<std::string> queries_of(const fs::path& results) {
  std::vector<std::string> queries;
  for (const ResultRow& row : read_results_csv(results))
    if (row.rank == 1) queries.push_back(row.query);
  return queries;
}

// A TUM RGB-D recording: an image every 50 ms from 1.05 s to 1.25 s, and ground truth every 10 ms
// but for a 100 ms gap from 1.10 s to 1.20 s, so that the image at 1.15 s has no pose within 20 ms.
class CliRecordingWithAGap : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string rgb = "# color images\n# timestamp filename\n", groundtruth = "# timestamp tx ty tz qx qy qz qw\n";
    int ms = 1050;
    for (const char* photo : kPhotos) {
      place(photo, recording() / fmt::format("rgb/{}.jpg", ms));
      rgb += fmt::format("1.{:03} rgb/{}.jpg\n", ms - 1000, ms);
      ms += 50;
    }
    for (ms = 1000; ms <= 1300; ms += 10)
      if (ms <= 1100 || ms >= 1200) groundtruth += fmt::format("1.{:03} {} 0 0 0 0 0 1\n", ms - 1000, ms / 10.0);
    test::write_bytes(recording() / "rgb.txt", rgb);
    test::write_bytes(recording() / "groundtruth.txt", groundtruth);
  }

  fs::path recording() const { return dir / "recording"; }
  std::string map() const { return (dir / "map.sqlite").string(); }
  std::string file(const std::string& name) const { return (dir / name).string(); }
  std::string gap_warning(const std::string& what) const {
    return "fmloc: warning: " + (recording() / "rgb.txt").string() + ": 1 of 5 images have no pose in " +
           (recording() / "groundtruth.txt").string() + " within 20 ms, " + what + ": \"rgb/1150.jpg\"\n";
  }

  test::TempDir dir;
  const std::string model = (test::clip_testdata() / "tiny-a").string();
};

TEST_F(CliRecordingWithAGap, BuildsLocalizesAndEvaluatesWithSkipUnposed) {
  const std::string sequence = recording().string();
  const auto refused = run_cli({"map", "build", "--model", model, "--sequence", sequence, "--out", map()});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("image \"rgb/1150.jpg\" has no pose in"), std::string::npos) << refused.err;

  const auto built = run_cli({"map", "build", "--model", model, "--sequence", sequence, "--out", map(), "--skip-unposed"});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  EXPECT_EQ(occurrences(built.err, gap_warning("skipped (--skip-unposed)")), 1u) << built.err;
  EXPECT_NE(built.err.find(": 4 frames, 4 encoded now"), std::string::npos) << built.err;

  const auto localized = run_cli({"localize", "--map", map(), "--sequence", sequence, "--out", file("skipped.csv"),
                                  "--skip-unposed"});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  EXPECT_EQ(occurrences(localized.err, gap_warning("skipped (--skip-unposed)")), 1u) << localized.err;
  EXPECT_EQ(queries_of(file("skipped.csv")),
            (std::vector<std::string>{"rgb/1050.jpg", "rgb/1100.jpg", "rgb/1200.jpg", "rgb/1250.jpg"}));

  const std::vector<std::string> eval = {"eval", "--map", map(), "--results", file("skipped.csv"), "--sequence",
                                         sequence, "--out-dir", file("eval")};
  const auto unevaluated = run_cli(eval);
  EXPECT_EQ(unevaluated.exit_code, 1);
  EXPECT_NE(unevaluated.err.find("image \"rgb/1150.jpg\" has no pose in"), std::string::npos) << unevaluated.err;
  std::vector<std::string> skipping = eval;
  skipping.push_back("--skip-unposed");
  const auto evaluated = run_cli(skipping);
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.err;
  EXPECT_EQ(occurrences(evaluated.err, gap_warning("skipped (--skip-unposed)")), 1u) << evaluated.err;
  // Every query is a reference of the map: each finds itself, 0 m away.
  EXPECT_NE(evaluated.out.find("| total | 4 | 4 | 0.00 | 0.00 |"), std::string::npos) << evaluated.out;
  EXPECT_TRUE(fs::exists(dir / "eval" / "eval.json"));
}

TEST_F(CliRecordingWithAGap, LocalizeNeedsNoPosesAndWarnsOnce) {
  const auto built = run_cli({"map", "build", "--model", model, "--sequence", recording().string(), "--out", map(),
                              "--skip-unposed"});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const auto localized =
      run_cli({"localize", "--map", map(), "--sequence", recording().string(), "--out", file("all.csv")});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  EXPECT_EQ(occurrences(localized.err, gap_warning("kept without a pose (--skip-unposed drops them)")), 1u)
      << localized.err;
  EXPECT_EQ(queries_of(file("all.csv")), (std::vector<std::string>{"rgb/1050.jpg", "rgb/1100.jpg", "rgb/1150.jpg",
                                                                    "rgb/1200.jpg", "rgb/1250.jpg"}));
}

// A VPR database with its images in subfolders (as some datasets keep them by year or by sequence),
// one at the top: every image is a frame, named by its path, and the build says what it found.
TEST(CliVprFolders, ADatabaseWithSubfoldersIsReadWhole) {
  test::TempDir dir;
  const std::vector<std::string> names = {"2019/@100@0@.jpg", "2019/@200@0@.jpg", "2020/@300@0@.jpg",
                                          "2020/@400@0@.jpg", "@500@0@.jpg"};
  for (std::size_t i = 0; i < names.size(); ++i)
    place(kPhotos[i], dir / "database" / names[i]);
  const std::string map = (dir / "map.sqlite").string();
  const auto built = run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(), "--sequence",
                              (dir / "database").string(), "--out", map});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  EXPECT_NE(built.err.find("map build: 5 images in 3 folders\n"), std::string::npos) << built.err;
  EXPECT_NE(built.err.find(": 5 frames, 5 encoded now"), std::string::npos) << built.err;
  const auto exported = run_cli({"map", "export", map, "--out", (dir / "poses.csv").string()});
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  for (const std::string& name : names) EXPECT_NE(read_file(dir / "poses.csv").find(name), std::string::npos) << name;
}

}  // namespace
}  // namespace fmloc
