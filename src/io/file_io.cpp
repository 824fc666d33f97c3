#include "fmloc/files.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "fmloc/error.hpp"

namespace fmloc {

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open: " + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw Error(path.string() + ": read error");
  return std::move(buffer).str();
}

void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
  write_file_atomic(path, {bytes});
}

namespace {

// A temporary beside the target under a name nobody can guess, created exclusively and without
// following a symlink: a file or link planted there beforehand cannot redirect the write.
int create_temporary(const std::filesystem::path& path, std::filesystem::path& tmp) {
  std::random_device random;
  for (int attempt = 0; attempt < 16; ++attempt) {
    tmp = path;
    tmp += fmt::format(".tmp-{:08x}{:08x}", random(), random());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd >= 0 || errno != EEXIST) return fd;
  }
  errno = EEXIST;
  return -1;
}

// After a rename the new name is durable only once its folder is on disk too.
void sync_folder(const std::filesystem::path& path) {
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // a folder we may not open for reading: the rename itself stands
  ::fsync(fd);         // some file systems refuse fsync on folders (EINVAL); nothing more to do then
  ::close(fd);
}

}  // namespace

void write_file_atomic(const std::filesystem::path& path, std::initializer_list<std::string_view> pieces) {
  std::filesystem::path tmp;
  const int fd = create_temporary(path, tmp);
  if (fd < 0) throw Error(path.string() + ": cannot create: " + std::strerror(errno));
  // Every failure closes the descriptor and removes the temporary before it throws.
  const auto fail = [&](const char* what, int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    return Error(path.string() + ": " + what + ": " + std::strerror(err));
  };
  for (std::string_view bytes : pieces) {
    const char* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
      const ssize_t n = ::write(fd, p, left);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw fail("write failed", n < 0 ? errno : ENOSPC);
      p += n;
      left -= static_cast<std::size_t>(n);
    }
  }
  if (::fsync(fd) != 0) throw fail("write failed", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw Error(path.string() + ": write failed: " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw Error(path.string() + ": cannot rename into place: " + std::strerror(err));
  }
  sync_folder(path);
}

}  // namespace fmloc
