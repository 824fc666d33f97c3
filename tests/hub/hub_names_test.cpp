// The hub's names and headers (hub/hub_names.hpp), checked without a server: what may become a
// path, and the numbers a server sends.
#include <gtest/gtest.h>

#include "hub/hub_names.hpp"

namespace fmloc::hub {
namespace {

TEST(HubNames, RepositoryIdsFollowTheHubsRules) {
  for (const char* id : {"openai/clip-vit-base-patch32", "laion/CLIP-ViT-bigG-14-laion2B-39B-b160k", "gpt2", "a.b_c"})
    EXPECT_TRUE(is_valid_repo_id(id)) << id;
  for (const char* id : {"", "/", "org/", "/name", "a/b/c", "../x", "org/..", "a--b", "a..b", "-a", "a.", "a b", "a/b\n"})
    EXPECT_FALSE(is_valid_repo_id(id)) << id;
  EXPECT_TRUE(is_valid_repo_id(std::string(96, 'a')));
  EXPECT_FALSE(is_valid_repo_id(std::string(97, 'a')));
}

TEST(HubNames, RevisionsAndFileNamesNeverClimbOut) {
  for (const char* revision : {"main", "v1.0", "refs/pr/1"}) EXPECT_TRUE(is_safe_relative_path(revision)) << revision;
  for (const char* revision : {"", "/main", "main/", "a//b", "..", "a/../b", "./a", "a\\b", "a\tb"})
    EXPECT_FALSE(is_safe_relative_path(revision)) << revision;
  EXPECT_TRUE(is_safe_name("0123abcdef"));
  for (const char* name : {"", ".", "..", "a/b", "a b", "\"x\""}) EXPECT_FALSE(is_safe_name(name)) << name;
}

TEST(HubNames, EtagsLoseTheirWeakPrefixAndQuotes) {
  EXPECT_EQ(unquote_etag("W/\"abc\""), "abc");
  EXPECT_EQ(unquote_etag("\"abc\""), "abc");
  EXPECT_EQ(unquote_etag("abc"), "abc");
  EXPECT_EQ(unquote_etag("\""), "\"");
  EXPECT_TRUE(is_hex(lower("ABCDEF0123"), 10));
  EXPECT_FALSE(is_hex("abcdefg123", 10));
  EXPECT_EQ(percent_encode("a b/é~"), "a%20b%2F%C3%A9~");
}

TEST(HubNames, NumbersFromAServerAreDigitsWithin64Bits) {
  EXPECT_EQ(parse_u64("18446744073709551615"), 18446744073709551615ull);
  for (const char* text : {"", "18446744073709551616", "-1", "+1", " 1", "1 ", "0x10", "1e3"})
    EXPECT_EQ(parse_u64(text), std::nullopt) << text;
  EXPECT_EQ(range_start("bytes 100-199/1000"), 100u);
  for (const char* header : {"bytes */1000", "bytes 99999999999999999999-1/2", "items 1-2/3", "bytes 100"})
    EXPECT_EQ(range_start(header), std::nullopt) << header;
  EXPECT_EQ(short_printable("ok\x1b[31m"), "ok\\x1b[31m");
  EXPECT_EQ(short_printable(std::string(50, 'x')), std::string(40, 'x') + "...");
}

}  // namespace
}  // namespace fmloc::hub
