#include "fmloc/sequence.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

constexpr char kHeader[] = "image,tx,ty,tz,qx,qy,qz,qw\n";

// Image files with placeholder bytes: the reader checks that images exist, it does not decode them.
void make_images(const TempDir& dir, const std::vector<std::string>& names) {
  for (const std::string& name : names) {
    fs::create_directories((dir / name).parent_path());
    test::write_bytes(dir / name, "not decoded");
  }
}

// The message of the fmloc::Error that reading the folder throws; checks that it is one line.
std::string read_error(const fs::path& dir, const SequenceOptions& options = {}) {
  try {
    read_sequence(dir, options);
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    return message;
  }
  ADD_FAILURE() << "no error for " << dir;
  return {};
}

// Checks that the message starts with "<file>:<line>: " and contains the problem.
void expect_error_at(const std::string& message, const fs::path& file, int line, const std::string& problem) {
  const std::string location = file.string() + ":" + std::to_string(line) + ": ";
  EXPECT_EQ(message.rfind(location, 0), 0u) << message << "\nexpected it to start with " << location;
  EXPECT_NE(message.find(problem), std::string::npos) << message << "\nexpected it to contain " << problem;
}

void expect_pose(const Frame& frame, std::array<double, 3> t, std::array<double, 4> q) {
  ASSERT_TRUE(frame.pose) << frame.name;
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(frame.pose->t[i], t[i]) << frame.name << " t" << i;
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(frame.pose->q[i], q[i]) << frame.name << " q" << i;
}

TEST(SequenceCsvTest, ReadsPosesRoomsAndImagesInSubfolders) {
  TempDir dir;
  make_images(dir, {"kitchen/001.jpg", "hall/a/002.png"});
  test::write_bytes(dir / "poses.csv",
                    "image,tx,ty,tz,qx,qy,qz,qw,room\n"
                    "kitchen/001.jpg,1.5,-2,0.25,0,0,0,1,kitchen\n"
                    "hall/a/002.png,3,4,5,0.5,0.5,0.5,0.5,hallway\n");
  const Sequence sequence = read_sequence(dir.path());
  EXPECT_EQ(sequence.dir, dir.path());
  ASSERT_EQ(sequence.frames.size(), 2u);
  EXPECT_EQ(sequence.frames[0].name, "kitchen/001.jpg");
  EXPECT_EQ(sequence.frames[0].image, dir / "kitchen/001.jpg");
  expect_pose(sequence.frames[0], {1.5, -2, 0.25}, {0, 0, 0, 1});
  EXPECT_EQ(sequence.frames[0].room, "kitchen");
  EXPECT_EQ(sequence.frames[1].image, dir / "hall/a/002.png");
  expect_pose(sequence.frames[1], {3, 4, 5}, {0.5, 0.5, 0.5, 0.5});
  EXPECT_EQ(sequence.frames[1].room, "hallway");
  EXPECT_TRUE(sequence.has_poses());
  EXPECT_TRUE(sequence.has_rooms());
  ASSERT_NE(sequence.find("hall/a/002.png"), nullptr);
  EXPECT_EQ(sequence.find("hall/a/002.png")->room, "hallway");
  EXPECT_EQ(sequence.find("002.png"), nullptr);
  EXPECT_DOUBLE_EQ(translation_distance(*sequence.frames[0].pose, *sequence.frames[1].pose),
                   std::sqrt(1.5 * 1.5 + 6 * 6 + 4.75 * 4.75));
}

TEST(SequenceCsvTest, AcceptsColumnsInAnyOrder) {
  TempDir dir;
  make_images(dir, {"a.jpg"});
  test::write_bytes(dir / "poses.csv", "room,qw,tz,image,qy,tx,qz,qx,ty\nlab,0.8,3,a.jpg,0,1,0,0.6,2\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 1u);
  expect_pose(sequence.frames[0], {1, 2, 3}, {0.6, 0, 0, 0.8});
  EXPECT_EQ(sequence.frames[0].room, "lab");
}

TEST(SequenceCsvTest, ReadsQuotedFields) {
  TempDir dir;
  make_images(dir, {"a,b.jpg", "c.jpg", "d.jpg"});
  test::write_bytes(dir / "poses.csv",
                    "image,room\n"
                    "\"a,b.jpg\",\"conference room, 2nd floor\"\n"
                    "c.jpg,\"the \"\"big\"\" hall\"\n"
                    "\"d.jpg\",\"two\nlines\"\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 3u);
  EXPECT_EQ(sequence.frames[0].name, "a,b.jpg");
  EXPECT_EQ(sequence.frames[0].room, "conference room, 2nd floor");
  EXPECT_EQ(sequence.frames[1].room, "the \"big\" hall");
  EXPECT_EQ(sequence.frames[2].name, "d.jpg");
  EXPECT_EQ(sequence.frames[2].room, "two\nlines");
  EXPECT_FALSE(sequence.has_poses());
}

TEST(SequenceCsvTest, LineNumbersCountLineBreaksInsideQuotes) {
  TempDir dir;
  make_images(dir, {"a.jpg"});
  test::write_bytes(dir / "poses.csv", "image,room\na.jpg,\"x\ny\"\nmissing.jpg,office\n");
  expect_error_at(read_error(dir.path()), dir / "poses.csv", 4, "image \"missing.jpg\" does not exist");
}

TEST(SequenceCsvTest, ListedImagesNeedNotExistWhenNotRequired) {
  TempDir dir;
  test::write_bytes(dir / "poses.csv", "image,tx,ty,tz,qx,qy,qz,qw\nmissing.jpg,1,2,3,0,0,0,1\n");
  const Sequence sequence = read_sequence(dir.path(), {.require_image_files = false});
  ASSERT_EQ(sequence.frames.size(), 1u);
  EXPECT_EQ(sequence.frames[0].image, dir.path() / "missing.jpg");
  EXPECT_NE(read_error(dir.path()).find("does not exist"), std::string::npos);
}

TEST(SequenceCsvTest, AcceptsBomCrlfAndBlankLines) {
  TempDir dir;
  make_images(dir, {"a.jpg", "b.jpg"});
  test::write_bytes(dir / "poses.csv",
                    "\xEF\xBB\xBFimage,tx,ty,tz,qx,qy,qz,qw,room\r\n"
                    "\r\n"
                    "a.jpg,1,2,3,0,0,0,1,\"office, east\"\r\n"
                    "\n"
                    "b.jpg,4,5,6,0,0,1,0,kitchen\r\n\r\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 2u);
  EXPECT_EQ(sequence.frames[0].name, "a.jpg");
  EXPECT_EQ(sequence.frames[0].room, "office, east");
  expect_pose(sequence.frames[1], {4, 5, 6}, {0, 0, 1, 0});
  EXPECT_EQ(sequence.frames[1].room, "kitchen");  // no stray \r
}

TEST(SequenceCsvTest, CountsBlankAndCrlfLinesInErrors) {
  TempDir dir;
  make_images(dir, {"a.jpg"});
  test::write_bytes(dir / "poses.csv",
                    "image,tx,ty,tz,qx,qy,qz,qw\r\n\r\na.jpg,1,2,3,0,0,0,1\r\n\r\na.jpg,1,2,3,0,0,0,1\r\n");
  expect_error_at(read_error(dir.path()), dir / "poses.csv", 5, "image \"a.jpg\" is listed twice (first on line 3)");
}

TEST(SequenceCsvTest, ImageColumnAloneHasNoPoses) {
  TempDir dir;
  make_images(dir, {"b.jpg", "a.jpg"});
  test::write_bytes(dir / "poses.csv", "image\nb.jpg\na.jpg\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 2u);
  EXPECT_EQ(sequence.frames[0].name, "b.jpg");  // file order, not sorted
  EXPECT_FALSE(sequence.frames[0].pose);
  EXPECT_FALSE(sequence.has_poses());
  EXPECT_FALSE(sequence.has_rooms());
  EXPECT_EQ(read_error(dir.path(), {.require_poses = true}),
            dir.path().string() + ": no poses (poses.csv with tx..qw columns or TUM groundtruth.txt); eval needs them");
}

TEST(SequenceCsvTest, EmptyRoomFieldMeansNoRoom) {
  TempDir dir;
  make_images(dir, {"a.jpg", "b.jpg"});
  test::write_bytes(dir / "poses.csv", "image,room\na.jpg,\nb.jpg,office\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 2u);
  EXPECT_FALSE(sequence.frames[0].room);
  EXPECT_EQ(sequence.frames[1].room, "office");
  EXPECT_TRUE(sequence.has_rooms());
}

TEST(SequenceCsvTest, NormalisesNearlyUnitQuaternions) {
  TempDir dir;
  make_images(dir, {"a.jpg", "b.jpg"});
  test::write_bytes(dir / "poses.csv",
                    std::string(kHeader) + "a.jpg,0,0,0,0.6003,0,0,0.8004\nb.jpg,0,0,0,0,0,0,0.9991\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 2u);
  expect_pose(sequence.frames[0], {0, 0, 0}, {0.6, 0, 0, 0.8});
  expect_pose(sequence.frames[1], {0, 0, 0}, {0, 0, 0, 1});
}

TEST(SequenceCsvTest, RejectsQuaternionsFarFromUnit) {
  TempDir dir;
  make_images(dir, {"a.jpg", "b.jpg"});
  for (const std::string q : {"0,0,0,1.0011", "0,0,0,0.9989", "0,0,0,0", "1,1,1,1"}) {
    SCOPED_TRACE(q);
    test::write_bytes(dir / "poses.csv", std::string(kHeader) + "a.jpg,0,0,0,0,0,0,1\nb.jpg,0,0,0," + q + "\n");
    expect_error_at(read_error(dir.path()), dir / "poses.csv", 3, "has norm");
  }
}

TEST(SequenceCsvTest, RejectsBadRowsNamingFileAndLine) {
  struct Case {
    std::string rows;  // after the header; the bad row is the last one, on line 3
    std::string problem;
  };
  const std::vector<Case> cases = {
      {"a.jpg,0,0,0,0,0,0,1\nmissing.jpg,0,0,0,0,0,0,1\n", "image \"missing.jpg\" does not exist"},
      {"a.jpg,0,0,0,0,0,0,1\nsub/missing.jpg,0,0,0,0,0,0,1\n", "image \"sub/missing.jpg\" does not exist"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,1.5x,0,0,0,0,0,1\n", "tx \"1.5x\" is not a number"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,0,,0,0,0,0,1\n", "ty \"\" is not a number"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,0,0, 1,0,0,0,1\n", "tz \" 1\" is not a number"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,0,0,nan,0,0,0,1\n", "tz \"nan\" is not finite"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,-inf,0,0,0,0,0,1\n", "tx \"-inf\" is not finite"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,0,0,0,0,0,0,1e400\n", "qw \"1e400\" is out of range"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,0,0,0,0,0,1\n", "7 fields, the header has 8"},
      {"a.jpg,0,0,0,0,0,0,1\nb.jpg,0,0,0,0,0,0,1,\n", "9 fields, the header has 8"},
      {"a.jpg,0,0,0,0,0,0,1\na.jpg,0,0,0,0,0,0,1\n", "image \"a.jpg\" is listed twice (first on line 2)"},
      {"a.jpg,0,0,0,0,0,0,1\n./a.jpg,0,0,0,0,0,0,1\n", "image \"./a.jpg\" is listed twice (first on line 2)"},
      {"a.jpg,0,0,0,0,0,0,1\n,0,0,0,0,0,0,1\n", "empty image name"},
      {"a.jpg,0,0,0,0,0,0,1\n/etc/passwd,0,0,0,0,0,0,1\n", "is not a path relative to the folder"},
      {"a.jpg,0,0,0,0,0,0,1\nb\"c.jpg,0,0,0,0,0,0,1\n", "quote inside an unquoted field"},
      {"a.jpg,0,0,0,0,0,0,1\n\"b.jpg\"x,0,0,0,0,0,0,1\n", "text after the closing quote"},
      {"a.jpg,0,0,0,0,0,0,1\n\"b.jpg,0,0,0,0,0,0,1\n\n", "quoted field is never closed"},
  };
  TempDir dir;
  make_images(dir, {"a.jpg", "b.jpg"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.rows);
    test::write_bytes(dir / "poses.csv", kHeader + c.rows);
    expect_error_at(read_error(dir.path()), dir / "poses.csv", 3, c.problem);
  }
}

TEST(SequenceCsvTest, RejectsBadHeadersNamingFileAndLine) {
  struct Case {
    std::string header;
    std::string problem;
  };
  const std::vector<Case> cases = {
      {"image,tx,ty,tz,qx,qy,qz,qw,floor,Room", "header has unknown columns \"floor\", \"Room\""},
      {"a.jpg,0,0,0,0,0,0,1", "header has unknown columns \"a.jpg\", \"0\""},
      {"tx,ty,tz,qx,qy,qz,qw,room", "header has no image column"},
      {"image,tx,ty,tz,qx,qy,qz", "header lacks the pose columns qw"},
      {"image,tx,ty,tz,room", "header lacks the pose columns qx, qy, qz, qw"},
      {"image,room,image", "header names column image twice"},
      {"image,tx,ty,tz,qx,qy,qz,qw,", "header has unknown columns \"\""},
  };
  TempDir dir;
  make_images(dir, {"a.jpg"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.header);
    test::write_bytes(dir / "poses.csv", "\n" + c.header + "\na.jpg,0,0,0,0,0,0,1\n");
    expect_error_at(read_error(dir.path()), dir / "poses.csv", 2, c.problem);
  }
}

TEST(SequenceCsvTest, RejectsFilesWithoutImages) {
  TempDir dir;
  make_images(dir, {"a.jpg"});
  const std::string file = (dir / "poses.csv").string();
  test::write_bytes(dir / "poses.csv", "");
  EXPECT_EQ(read_error(dir.path()), file + ": empty (expected the header image,tx,ty,tz,qx,qy,qz,qw)");
  test::write_bytes(dir / "poses.csv", "\xEF\xBB\xBF\r\n\n");
  EXPECT_EQ(read_error(dir.path()), file + ": empty (expected the header image,tx,ty,tz,qx,qy,qz,qw)");
  test::write_bytes(dir / "poses.csv", kHeader);
  EXPECT_EQ(read_error(dir.path()), file + ": lists no images");
}

TEST(SequenceCsvTest, PosesCsvWinsOverTum) {
  TempDir dir;
  make_images(dir, {"a.jpg", "rgb/1.png"});
  test::write_bytes(dir / "poses.csv", "image\na.jpg\n");
  test::write_bytes(dir / "rgb.txt", "1.0 rgb/1.png\n");
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), 1u);
  EXPECT_EQ(sequence.frames[0].name, "a.jpg");
}

// A scratch folder for the TUM RGB-D layout: rgb.txt and groundtruth.txt.
class SequenceTumTest : public ::testing::Test {
 protected:
  void write(const std::string& rgb, const std::string& groundtruth) {
    test::write_bytes(dir / "rgb.txt", rgb);
    test::write_bytes(dir / "groundtruth.txt", groundtruth);
  }
  std::vector<std::string> names(const Sequence& sequence) {
    std::vector<std::string> out;
    for (const Frame& frame : sequence.frames) out.push_back(frame.name);
    return out;
  }

  TempDir dir;
  static constexpr char kGroundtruth[] =
      "# ground truth trajectory\n"
      "# timestamp tx ty tz qx qy qz qw\n"
      "1305031102.1700 1 0 0 0 0 0 1\n"
      "1305031102.1800 2 0 0 0 0 0 1\n"
      "1305031102.2000 3 0 0 0 0 0 1\n";
};

TEST_F(SequenceTumTest, TakesTheNearestPoseWithin20ms) {
  make_images(dir, {"rgb/a.png", "rgb/b.png", "rgb/c.png", "rgb/d.png", "rgb/e.png"});
  write(
      "# color images\n"
      "# timestamp filename\n"
      "1305031102.175000 rgb/a.png\n"  // halfway between the first two: the earlier
      "1305031102.176 rgb/b.png\n"     // nearer the second
      "\n"
      "  1305031102.150000\trgb/c.png\r\n"  // exactly 20 ms before the first
      "1305031102.220000000 rgb/d.png\n"    // exactly 20 ms after the last
      "1305031102.1999999999 rgb/e.png\n",  // digits past nanoseconds are ignored
      kGroundtruth);
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(names(sequence),
            (std::vector<std::string>{"rgb/a.png", "rgb/b.png", "rgb/c.png", "rgb/d.png", "rgb/e.png"}));
  const std::vector<double> expected_tx = {1, 2, 1, 3, 3};
  for (std::size_t i = 0; i < expected_tx.size(); ++i)
    expect_pose(sequence.frames[i], {expected_tx[i], 0, 0}, {0, 0, 0, 1});
  EXPECT_EQ(sequence.frames[0].image, dir / "rgb/a.png");
  EXPECT_TRUE(sequence.has_poses());
  EXPECT_FALSE(sequence.has_rooms());
}

TEST_F(SequenceTumTest, AcceptsGroundtruthOutOfOrder) {
  make_images(dir, {"a.png"});
  write("10.0 a.png\n", "10.015 2 0 0 0 0 0 1\n9.99 1 0 0 0 0 0 1\n");
  expect_pose(read_sequence(dir.path()).frames.at(0), {1, 0, 0}, {0, 0, 0, 1});
}

TEST_F(SequenceTumTest, ImageWithoutPoseWithin20msIsAnError) {
  make_images(dir, {"rgb/a.png", "rgb/late.png"});
  write("1305031102.17 rgb/a.png\n# comment\n1305031102.220001 rgb/late.png\n", kGroundtruth);
  expect_error_at(read_error(dir.path()), dir / "rgb.txt", 3,
                  "image \"rgb/late.png\" has no pose in " + (dir / "groundtruth.txt").string() +
                      " within 20 ms (the nearest is 20.001 ms away)");
}

TEST_F(SequenceTumTest, SkipOptionDropsImagesWithoutPose) {
  make_images(dir, {"rgb/early.png", "rgb/a.png"});  // rgb/late.png need not exist: it is skipped
  write("1305031102.1 rgb/early.png\n1305031102.17 rgb/a.png\n1305031103 rgb/late.png\n", kGroundtruth);
  const Sequence sequence = read_sequence(dir.path(), {.skip_unmatched_tum_frames = true});
  EXPECT_EQ(names(sequence), std::vector<std::string>{"rgb/a.png"});
  EXPECT_TRUE(sequence.has_poses());

  write("1305031103 rgb/a.png\n", kGroundtruth);
  EXPECT_EQ(
      read_error(dir.path(), {.skip_unmatched_tum_frames = true}),
      (dir / "rgb.txt").string() + ": no image has a pose in " + (dir / "groundtruth.txt").string() + " within 20 ms");
}

// A recording with a gap: poses every 10 ms but none for 100 ms from 1.10 s, images every 50 ms;
// the image at 1.15 s is 50 ms from the nearest pose.
class SequenceTumGapTest : public SequenceTumTest {
 protected:
  void SetUp() override {
    std::string rgb, groundtruth;
    for (int ms = 1050; ms <= 1250; ms += 50) {
      rgb += fmt::format("{}.{:03} rgb/{}.png\n", ms / 1000, ms % 1000, ms);
      make_images(dir, {fmt::format("rgb/{}.png", ms)});
    }
    for (int ms = 1000; ms <= 1300; ms += 10)
      if (ms <= 1100 || ms >= 1200) groundtruth += fmt::format("{}.{:03} {} 0 0 0 0 0 1\n", ms / 1000, ms % 1000, ms);
    write(rgb, groundtruth);
    set_log_callback([this](LogLevel, std::string_view message) { warnings.emplace_back(message); });
  }
  void TearDown() override { set_log_callback({}); }

  std::vector<std::string> warnings;
};

TEST_F(SequenceTumGapTest, SkippingDropsTheFramesInTheGapAndListsThemOnce) {
  const Sequence sequence = read_sequence(dir.path(), {.require_poses = true, .skip_unmatched_tum_frames = true});
  EXPECT_EQ(names(sequence),
            (std::vector<std::string>{"rgb/1050.png", "rgb/1100.png", "rgb/1200.png", "rgb/1250.png"}));
  EXPECT_EQ(warnings, std::vector<std::string>{(dir / "rgb.txt").string() + ": 1 of 5 images have no pose in " +
                                               (dir / "groundtruth.txt").string() +
                                               " within 20 ms, skipped (SequenceOptions::skip_unmatched_tum_frames): "
                                               "\"rgb/1150.png\""});
}

TEST_F(SequenceTumGapTest, KeepingLeavesThemWithoutAPose) {
  const Sequence sequence = read_sequence(dir.path(), {.keep_unmatched_tum_frames = true});
  ASSERT_EQ(sequence.frames.size(), 5u);
  EXPECT_EQ(sequence.frames[2].name, "rgb/1150.png");
  EXPECT_FALSE(sequence.frames[2].pose);
  expect_pose(sequence.frames[3], {1200, 0, 0}, {0, 0, 0, 1});
  EXPECT_FALSE(sequence.has_poses());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("1 of 5 images have no pose"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("kept without a pose (SequenceOptions::skip_unmatched_tum_frames drops them): "
                             "\"rgb/1150.png\""),
            std::string::npos)
      << warnings[0];
  // Without either option the gap stops the reading, as before.
  EXPECT_NE(read_error(dir.path()).find("image \"rgb/1150.png\" has no pose"), std::string::npos);
}

TEST_F(SequenceTumGapTest, ALongListShowsTheFirstFiveAndACount) {
  std::string rgb;
  for (int i = 0; i < 7; ++i) rgb += fmt::format("{} gap{}.png\n", 5 + i, i);
  make_images(dir, {"gap0.png", "gap1.png", "gap2.png", "gap3.png", "gap4.png", "gap5.png", "gap6.png"});
  write(rgb + "1.1 rgb/1100.png\n", "1.1 0 0 0 0 0 0 1\n");
  EXPECT_EQ(read_sequence(dir.path(), {.skip_unmatched_tum_frames = true}).frames.size(), 1u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find(": 7 of 8 images have no pose"), std::string::npos) << warnings[0];
  EXPECT_TRUE(warnings[0].ends_with(
      ": \"gap0.png\", \"gap1.png\", \"gap2.png\", \"gap3.png\", \"gap4.png\" and 2 more"))
      << warnings[0];
}

TEST_F(SequenceTumTest, WithoutGroundtruthHasNoPoses) {
  make_images(dir, {"rgb/a.png", "rgb/b.png"});
  test::write_bytes(dir / "rgb.txt", "2.0 rgb/b.png\n1.0 rgb/a.png\n");
  const Sequence sequence = read_sequence(dir.path());
  EXPECT_EQ(names(sequence), (std::vector<std::string>{"rgb/b.png", "rgb/a.png"}));
  EXPECT_FALSE(sequence.frames[0].pose);
  EXPECT_FALSE(sequence.has_poses());
  EXPECT_EQ(read_error(dir.path(), {.require_poses = true}),
            dir.path().string() + ": no poses (poses.csv with tx..qw columns or TUM groundtruth.txt); eval needs them");
}

TEST_F(SequenceTumTest, RejectsBadLinesNamingFileAndLine) {
  struct Case {
    std::string rgb, groundtruth;
    std::string file;
    int line;
    std::string problem;
  };
  const std::string gt = "1.0 0 0 0 0 0 0 1\n";
  const std::vector<Case> cases = {
      {"1.0 a.png\n1.0 missing.png\n", gt, "rgb.txt", 2, "image \"missing.png\" does not exist"},
      {"1.0 a.png\n1.0 a.png\n", gt, "rgb.txt", 2, "image \"a.png\" is listed twice (first on line 1)"},
      {"1.0 a.png extra\n", gt, "rgb.txt", 1, "3 fields, expected 2 (timestamp filename)"},
      {"# c\n1,0 a.png\n", gt, "rgb.txt", 2, "timestamp \"1,0\" is not a time in seconds"},
      {"-1.0 a.png\n", gt, "rgb.txt", 1, "timestamp \"-1.0\" is not a time in seconds"},
      {"1e3 a.png\n", gt, "rgb.txt", 1, "timestamp \"1e3\" is not a time in seconds"},
      {"1.0 a.png\n", "1.0 0 0 0 0 0 1\n", "groundtruth.txt", 1, "7 fields, expected 8"},
      {"1.0 a.png\n", "# c\n1.0 0 0 x 0 0 0 1\n", "groundtruth.txt", 2, "tz \"x\" is not a number"},
      {"1.0 a.png\n", "1.0 0 0 0 0 0 0 inf\n", "groundtruth.txt", 1, "qw \"inf\" is not finite"},
      {"1.0 a.png\n", "1.0 0 0 0 0 0 0 2\n", "groundtruth.txt", 1, "has norm 2, not 1"},
      {"1.0 a.png\n", "1.0 0 0 0 0 0 0 1\n1.0.1 0 0 0 0 0 0 1\n", "groundtruth.txt", 2, "timestamp \"1.0.1\""},
  };
  make_images(dir, {"a.png"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.rgb + c.groundtruth);
    write(c.rgb, c.groundtruth);
    expect_error_at(read_error(dir.path()), dir / c.file, c.line, c.problem);
  }
}

TEST_F(SequenceTumTest, RejectsFilesWithoutEntries) {
  make_images(dir, {"a.png"});
  write("# only a comment\n\n", "1.0 0 0 0 0 0 0 1\n");
  EXPECT_EQ(read_error(dir.path()), (dir / "rgb.txt").string() + ": lists no images");
  write("1.0 a.png\n", "# only a comment\n");
  EXPECT_EQ(read_error(dir.path()), (dir / "groundtruth.txt").string() + ": lists no poses");
}

TEST(SequenceFolderTest, ListsTheFolderImagesSortedByName) {
  TempDir dir;
  make_images(dir, {"b.PNG", "a.jpg", "C.Jpeg", "a0.png", "notes.txt", "jpg", "sub/x.jpg"});
  fs::create_directories(dir / "folder.jpg");
  const Sequence sequence = read_sequence(dir.path());
  std::vector<std::string> names;
  for (const Frame& frame : sequence.frames) {
    names.push_back(frame.name);
    EXPECT_EQ(frame.image, dir / frame.name);
    EXPECT_FALSE(frame.pose);
    EXPECT_FALSE(frame.room);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"C.Jpeg", "a.jpg", "a0.png", "b.PNG", "sub/x.jpg"}));  // byte order
  EXPECT_EQ(sequence.image_folders, 2);
  EXPECT_FALSE(sequence.has_poses());
  EXPECT_EQ(read_error(dir.path(), {.require_poses = true}),
            dir.path().string() + ": no poses (poses.csv with tx..qw columns or TUM groundtruth.txt); eval needs them");
}

// VPR-methods-evaluation finds a dataset's images with
//   sorted(glob(f"{dataset_folder}/**/*.jpg", recursive=True))
// (github.com/gmberton/VPR-methods-evaluation, test_dataset.py, read_images_paths, commit
// 0ce8085): every .jpg of the folder and its subfolders, hidden folders excepted, sorted by path as
// Python compares strings. The expected list is what that line printed for this folder.
TEST(SequenceFolderTest, FindsImagesInSubfoldersAsVprMethodsEvaluationGlobs) {
  TempDir dir;
  make_images(dir, {"@1@2@.jpg", "2019/@3@4@.jpg", "2019-06/@5@6@.jpg", "2019/a/@7@8@.jpg", ".hidden/@9@9@.jpg",
                    "B/@0@0@.jpg", "2019/notes.txt"});
  const Sequence sequence = read_sequence(dir.path(), {.require_poses = true});
  EXPECT_EQ(sequence.layout, SequenceLayout::VprDatasets);
  std::vector<std::string> names;
  for (const Frame& frame : sequence.frames) {
    names.push_back(frame.name);
    EXPECT_EQ(frame.image, dir / frame.name);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"2019-06/@5@6@.jpg", "2019/@3@4@.jpg", "2019/a/@7@8@.jpg", "@1@2@.jpg",
                                             "B/@0@0@.jpg"}));
  expect_pose(sequence.frames[2], {7, 8, 0}, {0, 0, 0, 1});  // the file name's coordinates
  EXPECT_EQ(sequence.image_folders, 5);
}

// read_images_paths again: when "{dataset_folder}_images_paths.txt" exists, its lines
// (file.read().splitlines()) are the images, each dataset_folder + "/" + line, in the file's order.
TEST(SequenceFolderTest, ImagesPathsFileBesideTheFolderListsTheImages) {
  TempDir dir;
  make_images(dir, {"database/b/@1@1@.jpg", "database/a/@2@2@.jpg", "database/a/@3@3@.jpg"});
  test::write_bytes(dir / "database_images_paths.txt", "b/@1@1@.jpg\r\na/@2@2@.jpg\n");
  for (const fs::path& folder : {dir / "database", dir / "database/"}) {
    const Sequence sequence = read_sequence(folder);
    ASSERT_EQ(sequence.frames.size(), 2u) << folder;
    EXPECT_EQ(sequence.frames[0].name, "b/@1@1@.jpg");
    EXPECT_EQ(sequence.frames[1].name, "a/@2@2@.jpg");
    EXPECT_EQ(sequence.layout, SequenceLayout::VprDatasets);
    EXPECT_EQ(sequence.image_folders, 2);
  }
  test::write_bytes(dir / "database_images_paths.txt", "a/@2@2@.jpg\na/@9@9@.jpg\n");
  expect_error_at(read_error(dir / "database"), dir / "database_images_paths.txt", 2,
                  "image \"a/@9@9@.jpg\" does not exist");
  test::write_bytes(dir / "database_images_paths.txt", "../database/a/@2@2@.jpg\n");
  expect_error_at(read_error(dir / "database"), dir / "database_images_paths.txt", 1, "climbs out of the folder");
  test::write_bytes(dir / "database_images_paths.txt", "\n");
  EXPECT_EQ(read_error(dir / "database"), (dir / "database_images_paths.txt").string() + ": lists no images");
}

TEST(SequenceFolderTest, RejectsFoldersWithoutImages) {
  TempDir dir;
  make_images(dir, {"notes.txt", "sub/x.txt", ".thumbnails/x.jpg"});  // hidden folders are not searched
  EXPECT_EQ(read_error(dir.path()),
            dir.path().string() + ": no poses.csv, no rgb.txt and no .jpg, .jpeg or .png images");
  EXPECT_EQ(read_error(dir / "absent"), (dir / "absent").string() + ": not a folder");
  EXPECT_EQ(read_error(dir / "notes.txt"), (dir / "notes.txt").string() + ": not a folder");
}

TEST(SequenceLayoutTest, TellsWhichLayoutTheFolderHad) {
  TempDir csv, tum, images;
  make_images(csv, {"a.jpg"});
  test::write_bytes(csv / "poses.csv", "image\na.jpg\n");
  make_images(tum, {"a.png"});
  test::write_bytes(tum / "rgb.txt", "1.0 a.png\n");
  make_images(images, {"a.jpg"});
  EXPECT_EQ(read_sequence(csv.path()).layout, SequenceLayout::PosesCsv);
  EXPECT_EQ(read_sequence(tum.path()).layout, SequenceLayout::TumRgbd);
  EXPECT_EQ(read_sequence(images.path()).layout, SequenceLayout::ImageFolder);
}

// Names as gmberton's VPR-datasets-downloader writes them (Pitts30k, Tokyo 24/7, St Lucia, ...).
constexpr char kVprFull[] = "@0543256.96@4180019.62@10@S@037.75802@-122.51009@@@@@@@@@.jpg";
constexpr char kVprPano[] = "@0584353.04@4477032.06@17@T@040.44213@-079.99889@abc123@3@150@@@@@@.jpg";

TEST(SequenceVprTest, ReadsUtmPositionsFromImageNames) {
  TempDir dir;
  make_images(dir, {kVprPano, kVprFull, "@-12.5@3e2@.PNG", "notes.txt"});
  const Sequence sequence = read_sequence(dir.path(), {.require_poses = true});
  EXPECT_EQ(sequence.layout, SequenceLayout::VprDatasets);
  ASSERT_EQ(sequence.frames.size(), 3u);
  EXPECT_EQ(sequence.frames[0].name, "@-12.5@3e2@.PNG");  // sorted by name byte by byte
  expect_pose(sequence.frames[0], {-12.5, 300, 0}, {0, 0, 0, 1});
  EXPECT_EQ(sequence.frames[1].name, kVprFull);
  EXPECT_EQ(sequence.frames[1].image, dir / kVprFull);
  expect_pose(sequence.frames[1], {543256.96, 4180019.62, 0}, {0, 0, 0, 1});  // no orientation: identity
  EXPECT_EQ(sequence.frames[2].name, kVprPano);
  expect_pose(sequence.frames[2], {584353.04, 4477032.06, 0}, {0, 0, 0, 1});
  EXPECT_FALSE(sequence.has_rooms());
  EXPECT_TRUE(sequence.has_poses());
  EXPECT_NEAR(translation_distance(*sequence.frames[1].pose, *sequence.frames[2].pose),
              std::hypot(584353.04 - 543256.96, 4477032.06 - 4180019.62), 1e-6);
}

TEST(SequenceVprTest, PosesCsvWinsOverNames) {
  TempDir dir;
  make_images(dir, {kVprFull});
  test::write_bytes(dir / "poses.csv", std::string("image\n") + kVprFull + "\n");
  const Sequence sequence = read_sequence(dir.path());
  EXPECT_EQ(sequence.layout, SequenceLayout::PosesCsv);
  EXPECT_FALSE(sequence.has_poses());
}

TEST(SequenceVprTest, EveryImageMustCarryCoordinatesOnceOneDoes) {
  TempDir dir;
  make_images(dir, {kVprFull, "thumbnail.jpg"});
  EXPECT_EQ(read_error(dir.path()),
            (dir / "thumbnail.jpg").string() +
                ": no UTM coordinates in the name (@utm_east@utm_north@...@.jpg), unlike \"" + kVprFull +
                "\" (a VPR-datasets folder holds only such images)");
}

TEST(SequenceVprTest, RejectsNamesWithoutEastAndNorth) {
  struct Case {
    std::string name, problem;
  };
  const std::vector<Case> cases = {
      {"@abc@4180019.62@10@S@@@@@@@@@@@.jpg", "utm_east \"abc\" is not a number"},
      {"@@4180019.62@.jpg", "utm_east \"\" is not a number"},
      {"@543256.96@ 4180019.62@.jpg", "utm_north \" 4180019.62\" is not a number"},
      {"@543256.96@nan@.jpg", "utm_north \"nan\" is not a number"},
      {"@543256.96@4180019.62.jpg", "the name has no utm_north field"},
      {"@543256.96.jpg", "the name has no utm_east field"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    TempDir dir;
    make_images(dir, {kVprFull, c.name});
    EXPECT_EQ(read_error(dir.path()), (dir / c.name).string() + ": " + c.problem +
                                          " (VPR-datasets names are @utm_east@utm_north@...@.jpg)");
  }
}

TEST(SequenceVprTest, DatasetRootSaysWhichFolderGoesWhere) {
  TempDir dir;
  make_images(dir, {std::string("database/") + kVprFull, std::string("queries/") + kVprPano});
  EXPECT_EQ(read_error(dir.path()), dir.path().string() + ": a VPR dataset's root (database/ and queries/, no images): pass " +
                                        (dir / "database").string() + " to map build and " +
                                        (dir / "queries").string() + " to localize and eval");
  EXPECT_EQ(read_sequence(dir / "database").frames.size(), 1u);
  EXPECT_EQ(read_sequence(dir / "queries").layout, SequenceLayout::VprDatasets);
}

TEST(SequenceWriteTest, RoundTripKeepsEveryFrameExactly) {
  TempDir dir;
  make_images(dir, {"kitchen/001.jpg", "a,\"b\".png", "hall.jpg"});
  const double s = 1 / std::sqrt(30.0);
  const std::vector<Frame> frames = {
      {"kitchen/001.jpg", dir / "kitchen/001.jpg", Pose{{0.1, 1.0 / 3, -2e-300}, {1 * s, 2 * s, 3 * s, 4 * s}},
       "kitchen"},
      {"a,\"b\".png", dir / "a,\"b\".png", Pose{{123456789.123456789, -0.0, 1e300}, {0, 0, 0, 1}},
       "conference room, \"big\""},
      {"hall.jpg", dir / "hall.jpg", Pose{{std::nextafter(1.0, 2.0), 5, 6}, {0.5, -0.5, 0.5, -0.5}}, std::nullopt},
  };
  write_poses_csv(dir / "poses.csv", frames);
  const Sequence sequence = read_sequence(dir.path());
  ASSERT_EQ(sequence.frames.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& read = sequence.frames[i];
    SCOPED_TRACE(read.name);
    EXPECT_EQ(read.name, frames[i].name);
    EXPECT_EQ(read.image, frames[i].image);
    EXPECT_EQ(read.room, frames[i].room);
    ASSERT_TRUE(read.pose);
    EXPECT_EQ(read.pose->t, frames[i].pose->t);  // bit for bit
    EXPECT_EQ(read.pose->q, frames[i].pose->q);
  }
  EXPECT_EQ(read_file(dir / "poses.csv").substr(0, 33), "image,tx,ty,tz,qx,qy,qz,qw,room\nk");
}

TEST(SequenceWriteTest, WritesOnlyTheColumnsTheFramesHave) {
  TempDir dir;
  make_images(dir, {"a.jpg", "b.jpg"});
  const std::vector<Frame> frames = {{"a.jpg", dir / "a.jpg", std::nullopt, std::nullopt},
                                     {"b.jpg", dir / "b.jpg", std::nullopt, std::nullopt}};
  write_poses_csv(dir / "poses.csv", frames);
  EXPECT_EQ(read_file(dir / "poses.csv"), "image\na.jpg\nb.jpg\n");
  EXPECT_FALSE(read_sequence(dir.path()).has_poses());
}

TEST(SequenceWriteTest, RefusesFramesWithAndWithoutPoses) {
  TempDir dir;
  const std::vector<Frame> frames = {{"a.jpg", dir / "a.jpg", Pose{{0, 0, 0}, {0, 0, 0, 1}}, std::nullopt},
                                     {"b.jpg", dir / "b.jpg", std::nullopt, std::nullopt}};
  try {
    write_poses_csv(dir / "poses.csv", frames);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "poses.csv").string() +
                                         ": frame \"b.jpg\" has no pose while others have (poses.csv has poses for "
                                         "all frames or none)");
  }
  EXPECT_FALSE(fs::exists(dir / "poses.csv"));
}

}  // namespace
}  // namespace fmloc
