#include "io/frame_names.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

namespace fmloc {
namespace {

TEST(FrameNames, ExactNamesAndPathsEndingInThem) {
  const FrameNames names({"a.jpg", "night/b.jpg", "day/b.jpg"}, "query");
  EXPECT_EQ(names.find("a.jpg", "f"), 0u);
  EXPECT_EQ(names.find("/data/queries/a.jpg", "f"), 0u);
  EXPECT_EQ(names.find("night/b.jpg", "f"), 1u);
  EXPECT_EQ(names.find("/data/queries/day/b.jpg", "f"), 2u);
  EXPECT_EQ(names.find("c.jpg", "f"), std::nullopt);
  EXPECT_EQ(names.find("", "f"), std::nullopt);
  // A component must match whole: "xa.jpg" is not "a.jpg".
  EXPECT_EQ(names.find("/data/xa.jpg", "f"), std::nullopt);
}

TEST(FrameNames, TheFileNameDecidesWhenItIsOneFramesOnly) {
  const FrameNames names({"seq1/rgb/1.png", "seq1/rgb/2.png"}, "reference");
  EXPECT_EQ(names.find("/elsewhere/2.png", "f"), 1u);
  EXPECT_EQ(names.find("2.png", "f"), 1u);
}

TEST(FrameNames, TheLongestMatchingNameWins) {
  const FrameNames names({"x.jpg", "sub/x.jpg"}, "query");
  EXPECT_EQ(names.find("/root/sub/x.jpg", "f"), 1u);
  EXPECT_EQ(names.find("/root/other/x.jpg", "f"), 0u);
}

TEST(FrameNames, AnAmbiguousFileNameListsBothFrames) {
  const FrameNames names({"night/b.jpg", "day/b.jpg"}, "query");
  EXPECT_EQ(test::error_of([&] { names.find("/other/b.jpg", "preds.txt"); }),
            "preds.txt: \"/other/b.jpg\" is ambiguous: by its file name it is any of the query frames "
            "\"night/b.jpg\" and \"day/b.jpg\"");
}

}  // namespace
}  // namespace fmloc
