#include "io/huge_page_arena.hpp"

#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

std::size_t round_up(std::size_t n, std::size_t to) { return (n + to - 1) / to * to; }

}  // namespace

HugePageArena::HugePageArena(std::size_t block_bytes) : block_bytes_(round_up(std::max<std::size_t>(block_bytes, 1), kHugePage)) {}

HugePageArena::~HugePageArena() {
  for (const Block& b : blocks_) ::munmap(b.data, b.size);
}

void HugePageArena::new_block(std::size_t bytes) {
  const std::size_t size = round_up(std::max(bytes, block_bytes_), kHugePage);
  // mmap aligns to 4 KiB only: map one huge page more and trim both ends to a 2 MiB boundary.
  void* raw = ::mmap(nullptr, size + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED)
    throw Error("cannot reserve " + std::to_string(size >> 20) + " MiB of memory: " + std::strerror(errno));
  auto* begin = static_cast<std::byte*>(raw);
  auto* aligned = reinterpret_cast<std::byte*>(round_up(reinterpret_cast<std::uintptr_t>(begin), kHugePage));
  if (aligned > begin) ::munmap(begin, static_cast<std::size_t>(aligned - begin));
  const std::size_t tail = static_cast<std::size_t>(begin + size + kHugePage - (aligned + size));
  if (tail > 0) ::munmap(aligned + size, tail);
  // Only advice: without transparent huge pages the block works with small pages.
  ::madvise(aligned, size, MADV_HUGEPAGE);
  blocks_.push_back({aligned, size, 0});
}

void* HugePageArena::allocate(std::size_t bytes) {
  bytes = round_up(std::max<std::size_t>(bytes, 1), kAlignment);
  // A request that does not fit starts a new block (one of its own when larger than the block
  // size); the old block's unused rest is address space only.
  if (blocks_.empty() || blocks_.back().size - blocks_.back().used < bytes) new_block(bytes);
  Block& block = blocks_.back();
  void* p = block.data + block.used;
  block.used += bytes;
  return p;
}

std::size_t HugePageArena::reserved_bytes() const {
  std::size_t total = 0;
  for (const Block& b : blocks_) total += b.size;
  return total;
}

}  // namespace fmloc
