#include "io/sha256.hpp"

#include <gtest/gtest.h>

#include <stop_token>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

// FIPS 180-2's example "abc", as bytes and as a file; a stop requested before the end cancels.
TEST(Sha256, FileDigestsMatchTheStandardsExampleAndAStopCancelsThem) {
  const test::TempDir dir;
  const auto file = dir.path() / "abc.txt";
  test::write_bytes(file, "abc");
  const std::string expected = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
  EXPECT_EQ(sha256_hex("abc"), expected);
  EXPECT_EQ(sha256_file_hex(file), expected);
  std::stop_source stop;
  stop.request_stop();
  EXPECT_THROW(sha256_file_hex(file, stop.get_token()), Cancelled);
}

}  // namespace
}  // namespace fmloc
