#pragma once
// The pieces of replacing a file in one step (write_file_atomic), for writers that need them
// apart: a download that grows over several calls, a symlink put in place.
#include <cstdint>
#include <filesystem>
#include <string_view>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <random>

#include "fmloc/core.hpp"

namespace fmloc {

// Creates something new beside `path` under a name nobody can guess (PATH.tmp-RANDOM), with
// `create(name)`, which must fail with EEXIST rather than reuse or follow what is there: a file or
// symlink planted at a predictable name cannot redirect the write. Returns the name.
template <typename Create>
std::filesystem::path create_beside(const std::filesystem::path& path, Create create) {
  std::random_device random;  // the kernel's random source
  for (int attempt = 0; attempt < 16; ++attempt) {
    std::filesystem::path tmp = path;
    tmp += fmt::format(".tmp-{:08x}{:08x}", random(), random());
    if (create(tmp.c_str())) return tmp;
    if (errno != EEXIST) throw Error(fmt::format("{}: cannot create: {}", tmp.string(), std::strerror(errno)));
  }
  throw Error(fmt::format("{}: cannot create a temporary file beside it", path.string()));
}

// Writes every byte, retrying after signals; throws naming `path`.
void write_all(int fd, std::string_view bytes, const std::filesystem::path& path);

// Makes the renames into `folder` durable: without it a crash can lose a new name whose bytes were
// synced. A folder that cannot be opened for reading, or a file system that cannot sync folders
// (EINVAL), leaves the rename as it stands; any other failure throws.
void sync_folder(const std::filesystem::path& folder);

}  // namespace fmloc
