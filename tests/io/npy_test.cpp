#include "io/npy.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::error_of;
using test::TempDir;

// Files that numpy.save wrote (the official Patch-NetVLAD code's outputs): reading one and writing it
// back gives the same bytes, header padding included.
TEST(Npy, WritesWhatNumpyWrites) {
  const fs::path folder = test::testdata("patchnetvlad") / "reference/performance";
  for (const char* name : {"index/globalfeats.npy", "netvlad_candidates.npy", "scores_raw.npy",
                           "index/patchfeats_psize2_tokyo_db.npy"}) {
    SCOPED_TRACE(name);
    const NpyFile npy(folder / name);
    const std::size_t bytes = npy.header().elements() * npy.header().dtype.size;
    EXPECT_EQ(npy_bytes(npy.header(), {npy.data(), bytes}), read_file(folder / name));
  }
}

TEST(Npy, ReadsShapeDtypeAndValues) {
  const TempDir dir;
  const float values[] = {1.5f, -2, 3, 4, 5, 6};
  write_npy(dir.path() / "a.npy", NpyDtype{'f', 4}, {2, 3}, std::span<const float>(values));
  const NpyFile npy(dir.path() / "a.npy");
  EXPECT_EQ(npy.header().shape_text(), "(2, 3)");
  EXPECT_EQ(npy.header().dtype.descr(), "<f4");
  EXPECT_EQ(npy.value(0), 1.5);
  EXPECT_EQ(npy.value(5), 6);
}

TEST(Npy, RefusesTruncatedDataAndHugeShapes) {
  const TempDir dir;
  const std::int64_t values[] = {1, 2, 3};
  const std::string bytes = npy_bytes(NpyHeader{NpyDtype{'i', 8}, false, {3}}, {reinterpret_cast<const std::uint8_t*>(values), 24});
  write_file_atomic(dir.path() / "short.npy", std::string_view(bytes).substr(0, bytes.size() - 1));
  EXPECT_EQ(error_of([&] { NpyFile(dir.path() / "short.npy"); }), (dir.path() / "short.npy").string() + ": 23 bytes of data, a (3,) array of 8-byte values has 24 (truncated)");
  write_file_atomic(dir.path() / "huge.npy", npy_bytes(NpyHeader{NpyDtype{'f', 8}, false, {1ull << 40, 1ull << 40}}, {}));
  EXPECT_EQ(error_of([&] { NpyFile(dir.path() / "huge.npy"); }), (dir.path() / "huge.npy").string() + ": shape (1099511627776, 1099511627776) is too large");
}

}  // namespace
}  // namespace fmloc
