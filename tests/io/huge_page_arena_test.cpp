#include "io/huge_page_arena.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "io/mapped_file.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

bool overlap(const std::byte* a, std::size_t an, const std::byte* b, std::size_t bn) { return a < b + bn && b < a + an; }

TEST(HugePageArena, GivesAlignedZeroedDisjointMemory) {
  HugePageArena arena(4u << 20);
  struct Piece {
    std::byte* data;
    std::size_t size;
  };
  std::vector<Piece> pieces;
  // Small pieces, one that fills the rest of a block, and ones larger than a block.
  for (std::size_t size : {1u, 100u, 4096u, 3u << 20, 1u << 20, 9u << 20, 64u, 5u << 20}) {
    auto* p = static_cast<std::byte*>(arena.allocate(size));
    ASSERT_EQ(reinterpret_cast<std::uintptr_t>(p) % HugePageArena::kAlignment, 0u) << size;
    EXPECT_TRUE(std::all_of(p, p + size, [](std::byte b) { return b == std::byte{0}; })) << size;
    for (const Piece& other : pieces) ASSERT_FALSE(overlap(p, size, other.data, other.size)) << size;
    std::memset(p, 0xab, size);  // writable to its last byte
    pieces.push_back({p, size});
  }
  for (const Piece& piece : pieces)
    EXPECT_TRUE(std::all_of(piece.data, piece.data + piece.size, [](std::byte b) { return b == std::byte{0xab}; }));
  EXPECT_EQ(arena.reserved_bytes() % HugePageArena::kHugePage, 0u);
  EXPECT_GE(arena.reserved_bytes(), std::size_t{(3u << 20) + (1u << 20) + (9u << 20) + (5u << 20)});
}

TEST(HugePageArena, EmptyArenaReservesNothing) {
  const HugePageArena arena;
  EXPECT_EQ(arena.reserved_bytes(), 0u);
}

TEST(MappedFile, ReleasedPagesReadTheSameBytesAgain) {
  const test::TempDir dir;
  const auto file = dir / "data.bin";
  std::string bytes(3 * 4096 + 123, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 7 + 1);
  test::write_bytes(file, bytes);
  const MappedFile mapped(file);
  ASSERT_EQ(mapped.size(), bytes.size());
  const std::string before(reinterpret_cast<const char*>(mapped.data()), mapped.size());
  mapped.release(10, 2 * 4096);            // an unaligned range: only the page wholly inside it goes
  mapped.release(0, mapped.size() + 100);  // a range past the end is cut at the end
  mapped.release(mapped.size(), 0);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(mapped.data()), mapped.size()), bytes);
  EXPECT_EQ(before, bytes);
}

}  // namespace
}  // namespace fmloc
