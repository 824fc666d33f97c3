#include "io/ini.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::error_of;

// What Python 3.11's configparser.ConfigParser() gives for the same text (checked with Python).
TEST(IniFile, ReadsAsConfigparserDoes) {
  const IniFile ini(
      "# a comment\n"
      "; another\n"
      "[DEFAULT]\n"
      "root = /data\n"
      "\n"
      "[Paths]\n"
      "  ImageResizeW   =  640  \n"
      "Matcher: RANSAC\n"
      "name = a # not a comment: no inline comments\n"
      "list = 1,5,\n"
      "   10\n"
      "\n"
      "   # a comment inside the value is skipped\n"
      "   20\n"
      "\n"
      "images = %(root)s/images and 100%%\n"
      "empty =\n"
      "a = b = c\n"
      "[x] = y\n"
      "\r\n"
      "[other]\r\n"
      "k=v\r",
      "test.ini");
  EXPECT_EQ(ini.sections(), (std::vector<std::string>{"Paths", "x", "other"}));
  EXPECT_FALSE(ini.has_section("paths"));  // section names keep their case
  EXPECT_EQ(ini.get("Paths", "imageresizew"), "640");
  EXPECT_EQ(ini.get("Paths", "IMAGERESIZEW"), "640");
  EXPECT_EQ(ini.get("Paths", "matcher"), "RANSAC");
  EXPECT_EQ(ini.get("Paths", "name"), "a # not a comment: no inline comments");
  EXPECT_EQ(ini.get("Paths", "list"), "1,5,\n10\n\n20");
  EXPECT_EQ(ini.get("Paths", "images"), "/data/images and 100%");
  EXPECT_EQ(ini.get("Paths", "empty"), "");
  EXPECT_EQ(ini.get("Paths", "a"), "b = c");  // split at the first delimiter
  EXPECT_EQ(ini.get("Paths", "root"), "/data");  // from [DEFAULT]
  EXPECT_EQ(ini.get("Paths", "missing"), std::nullopt);
  EXPECT_EQ(ini.get("nope", "root"), std::nullopt);
  EXPECT_EQ(ini.keys("Paths"), (std::vector<std::string>{"a", "empty", "imageresizew", "images", "list", "matcher",
                                                          "name", "root"}));
  // "[x] = y" is the header of section "x" (configparser matches the header first, and ignores the rest).
  EXPECT_EQ(ini.keys("x"), (std::vector<std::string>{"root"}));
  EXPECT_EQ(ini.get("other", "k"), "v");
}

TEST(IniFile, RefusesWhatConfigparserRefuses) {
  const auto error = [](const char* text) { return error_of([&] { IniFile(text, "c.ini"); }); };
  EXPECT_EQ(error("key = value\n"), "c.ini: line 1: a key before the first [section]");
  EXPECT_EQ(error("[a]\nk = 1\nK = 2\n"), "c.ini: line 3: key 'k' is repeated in [a]");
  EXPECT_EQ(error("[a]\n[b]\n[a]\n"), "c.ini: line 3: section [a] is repeated");
  EXPECT_EQ(error("[a]\njust words\n"), "c.ini: line 2: 'just words' is neither a [section] nor key = value");
  EXPECT_EQ(error("[a]\n = 1\n"), "c.ini: line 2: a value without a key");
  EXPECT_EQ(error("[a]\n[]\n"), "c.ini: line 2: '[]' is neither a [section] nor key = value");
  const IniFile bad("[a]\np = 5%\nloop = %(loop)s\nmissing = %(nothing)s\nopen = %(p\n", "c.ini");
  EXPECT_EQ(error_of([&] { bad.get("a", "p"); }), "c.ini: [a] p: '%' must be followed by '%' or '(' (write %% for a %)");
  EXPECT_EQ(error_of([&] { bad.get("a", "loop"); }), "c.ini: [a] loop: interpolation deeper than 10 levels");
  EXPECT_EQ(error_of([&] { bad.get("a", "missing"); }), "c.ini: [a] missing: %(nothing)s names no key");
  EXPECT_EQ(error_of([&] { bad.get("a", "open"); }), "c.ini: [a] open: a '%(' without ')s'");
  // Exponential growth through references is capped.
  std::string text = "[a]\nk0 = x\n";
  for (int i = 1; i <= 9; ++i) {
    text += fmt::format("k{} = ", i);
    for (int j = 0; j < 8; ++j) text += fmt::format("%(k{})s", i - 1);
    text += "\n";
  }
  const IniFile huge(text, "c.ini");
  EXPECT_EQ(error_of([&] { huge.get("a", "k9"); }), "c.ini: [a] k9: more than 1000 interpolations");
}

}  // namespace
}  // namespace fmloc
