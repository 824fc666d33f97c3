#pragma once
// Memory for data that lives as long as a model and is written once: the packed weights. It comes
// in large blocks of anonymous memory, 2 MiB-aligned and advised for transparent huge pages, so
// that filling 600 MB of weights takes a few hundred page faults instead of 150,000 (fresh 4 KiB
// pages cost ~10 µs each in our VMs). Untouched parts of a block use no memory.
#include <cstddef>
#include <vector>

namespace fmloc {

class HugePageArena {
 public:
  static constexpr std::size_t kAlignment = 64;           // of every allocation (a cache line, an AVX-512 vector)
  static constexpr std::size_t kHugePage = 2u << 20;      // of every block
  explicit HugePageArena(std::size_t block_bytes = 64u << 20);
  ~HugePageArena();
  HugePageArena(const HugePageArena&) = delete;
  HugePageArena& operator=(const HugePageArena&) = delete;

  // bytes of zeroed memory aligned to kAlignment, valid until the arena is destroyed; a request
  // larger than the block size gets a block of its own. Throws fmloc::Error when the system has
  // no memory left.
  void* allocate(std::size_t bytes);
  std::size_t reserved_bytes() const;  // address space of all blocks

 private:
  struct Block {
    std::byte* data;
    std::size_t size, used;
  };
  void new_block(std::size_t bytes);
  std::size_t block_bytes_;
  std::vector<Block> blocks_;
};

}  // namespace fmloc
