#pragma once
// The one way fmloc opens a file it reads (read_file, MappedFile): open once, without blocking on
// a FIFO, and check the opened descriptor, never the path again.
#include <cstdint>
#include <filesystem>

namespace fmloc {

// A descriptor (O_RDONLY | O_CLOEXEC) of `path` and its size. The open follows symlinks but uses
// O_NONBLOCK, so a FIFO cannot block it; fstat of the descriptor must say a regular file. Throws
// fmloc::Error naming the file (and what it is: a folder, a FIFO, a character device, a symlink to
// one) otherwise; nothing stays open then.
int open_regular_file(const std::filesystem::path& path, std::uint64_t& size);

}  // namespace fmloc
