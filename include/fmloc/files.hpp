#pragma once
// Whole-file reads and crash-safe writes, the way fmloc reads and writes its files: write to a
// temporary beside the target, fsync, rename, so that an interrupted run never leaves a
// half-written output that looks complete.
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>

#include "fmloc/export.hpp"

namespace fmloc {

// What read_file reads at most, by kind of file. Tables (poses.csv, TUM files, results, score
// and pair CSVs) and images get the default; the small files get the small cap: model configs,
// vocab.json and merges.txt, label and landmark lists, TOML configs, hub refs (CLIP's vocab.json
// is 0.9 MB, merges.txt 0.5 MB).
inline constexpr std::uint64_t kMaxReadFileBytes = std::uint64_t{1} << 30;    // 1 GiB
inline constexpr std::uint64_t kMaxSmallFileBytes = std::uint64_t{16} << 20;  // 16 MiB

// The whole file. It is opened once (following symlinks, never blocking: a FIFO is opened
// O_NONBLOCK) and must be a regular file by fstat of the opened descriptor: a folder, a FIFO, a
// device (a symlink to /dev/zero) or a socket is refused, and so is a file of more than max_bytes
// (or that grows past it while read). Throws fmloc::Error naming the file. A command-line config
// file (--config) is read with read_file(file, kMaxSmallFileBytes) and then parsed from memory.
FMLOC_API std::string read_file(const std::filesystem::path& path, std::uint64_t max_bytes = kMaxReadFileBytes);
FMLOC_API void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);
// The same for a file made of several pieces, written one after another without joining them.
FMLOC_API void write_file_atomic(const std::filesystem::path& path, std::initializer_list<std::string_view> pieces);

}  // namespace fmloc
