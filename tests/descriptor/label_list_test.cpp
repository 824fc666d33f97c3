#include "descriptor/label_list.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "fmloc/core.hpp"
#include "fmloc/landmarks.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::error_of;

TEST(LabelList, ReadsLabelsSkippingBlankLinesAndComments) {
  test::TempDir dir;
  test::write_bytes(dir / "labels.txt", "\xEF\xBB\xBF# objects\nchair\n\n  living wall portrait  \r\n# end\nexit sign");
  EXPECT_EQ(read_label_file(dir / "labels.txt"), (std::vector<std::string>{"chair", "living wall portrait", "exit sign"}));
}

TEST(LabelList, ShippedListsAreValidAndDisjoint) {
  const auto coco = read_label_file(test::repo_data_dir() / "coco_labels.txt");
  EXPECT_EQ(coco.size(), 80u);
  EXPECT_EQ(coco.front(), "person");
  const auto indoor = read_label_file(test::repo_data_dir() / "indoor_labels.txt");
  for (const char* paper_label : {"living wall portrait", "projector screen", "conference room table", "fire extinguisher",
                                  "exit sign", "whiteboard", "pinboard", "dishwasher machine", "flipchart"})
    EXPECT_NE(std::find(indoor.begin(), indoor.end(), paper_label), indoor.end()) << paper_label;
  EXPECT_EQ(extend_labels(coco, indoor, "indoor_labels.txt").size(), coco.size() + indoor.size());
  const auto rooms = read_label_file(test::repo_data_dir() / "room_labels.txt");
  for (const char* room : {"kitchen", "hallway", "conference room", "office"})
    EXPECT_NE(std::find(rooms.begin(), rooms.end(), room), rooms.end()) << room;
}

TEST(LabelList, DuplicatesAndEmptyListsAreErrors) {
  test::TempDir dir;
  test::write_bytes(dir / "dup.txt", "chair\ncup\n chair\n");
  EXPECT_EQ(error_of([&] { read_label_file(dir / "dup.txt"); }),
            (dir / "dup.txt").string() + ":3: duplicate label 'chair' (first on line 1)");
  test::write_bytes(dir / "empty.txt", "# nothing\n\n");
  EXPECT_NE(error_of([&] { read_label_file(dir / "empty.txt"); }).find("empty.txt: no labels"), std::string::npos);
  EXPECT_NE(error_of([&] { read_label_file(dir / "missing.txt"); }).find("missing.txt"), std::string::npos);
  EXPECT_EQ(error_of([&] { extend_labels({"chair"}, {"cup", "chair"}, "extra.txt"); }),
            "extra.txt: label 'chair' is already in the label list");
  EXPECT_EQ(error_of([&] { extend_labels({"chair"}, {" "}, "--labels"); }), "--labels: empty label");
}

// Map labels are anyone's text: every one must come back from a landmark file as it went in, and
// none may pass for a comment or the rule line.
TEST(LandmarkFileTest, AnyLabelRoundTripsAndOldFilesReadAsBefore) {
  test::TempDir dir;
  const std::vector<std::string> hostile = {"#chair", "# landmark-rule: restrict", "lamp ", " rug", "two\nlines",
                                            "back\\slash", "", "tab\tinside", "\\x41", "\\e", "plain"};
  for (const LandmarkRule rule : {LandmarkRule::Intersect, LandmarkRule::Restrict}) {
    write_landmark_file(dir / "landmarks.txt", {hostile, rule}, {"a comment"});
    const LandmarkFile read = read_landmark_file(dir / "landmarks.txt");
    EXPECT_EQ(read.landmarks, hostile) << read_file(dir / "landmarks.txt");
    EXPECT_EQ(read.rule, rule);
  }
  // Labels that read back as they are are written as they are: the files earlier fmloc wrote.
  write_landmark_file(dir / "plain.txt", {{"chair", "desk lamp", "tv"}, LandmarkRule::Restrict}, {"learned"});
  EXPECT_EQ(read_file(dir / "plain.txt"), "# learned\n# landmark-rule: restrict\nchair\ndesk lamp\ntv\n");
  // A file without the escape line reads as before: trimmed, comments skipped, backslashes kept.
  test::write_bytes(dir / "old.txt", "# landmark-rule: intersect\n# a comment\n  chair  \nback\\x41slash\n\\e\n");
  EXPECT_EQ(read_landmark_file(dir / "old.txt").landmarks,
            (std::vector<std::string>{"chair", "back\\x41slash", "\\e"}));
  // A backslash that is no escape, after the escape line, names the file and line.
  test::write_bytes(dir / "bad.txt",
                    "# labels escaped: \\\\ is a backslash, \\xHH the byte HH, \\e alone an empty label\nok\nbad\\q\n");
  const std::string error = error_of([&] { read_landmark_file(dir / "bad.txt"); });
  EXPECT_NE(error.find((dir / "bad.txt").string() + ":3: 'bad\\q' has a backslash"), std::string::npos) << error;
}

TEST(LabelList, PromptTemplate) {
  EXPECT_EQ(fill_prompt("a photo of a {}", "fire extinguisher"), "a photo of a fire extinguisher");
  EXPECT_EQ(fill_prompt("{} or {}?", "cup"), "cup or cup?");
  EXPECT_NE(error_of([] { fill_prompt("a photo", "cup"); }).find("has no {}"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
