#include "descriptor/label_list.hpp"

#include <gtest/gtest.h>

#include <algorithm>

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

TEST(LabelList, PromptTemplate) {
  EXPECT_EQ(fill_prompt("a photo of a {}", "fire extinguisher"), "a photo of a fire extinguisher");
  EXPECT_EQ(fill_prompt("{} or {}?", "cup"), "cup or cup?");
  EXPECT_NE(error_of([] { fill_prompt("a photo", "cup"); }).find("has no {}"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
