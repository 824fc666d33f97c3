#include "fmloc/core.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>

#include "io/atomic_files.hpp"
#include "io/regular_file.hpp"
#include "io/text.hpp"

namespace fmloc {

namespace {

std::string what_it_is(const struct stat& st) {
  if (S_ISDIR(st.st_mode)) return "a folder";
  if (S_ISFIFO(st.st_mode)) return "a FIFO";
  if (S_ISCHR(st.st_mode)) return "a character device";
  if (S_ISBLK(st.st_mode)) return "a block device";
  if (S_ISSOCK(st.st_mode)) return "a socket";
  return "a special file";
}

}  // namespace

int open_regular_file(const std::filesystem::path& path, std::uint64_t& size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw Error(path.string() + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw Error(path.string() + ": cannot stat: " + std::strerror(err));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    std::error_code ec;
    const std::filesystem::path target = std::filesystem::read_symlink(path, ec);  // for the message only
    const std::string via = ec ? "" : " (a symbolic link to " + target.string() + ")";
    throw Error(fmt::format("{}: {}{}, not a regular file; fmloc reads only regular files", path.string(),
                            what_it_is(st), via));
  }
  // Reads block again as they do for any regular file (O_NONBLOCK changes nothing for those).
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  size = static_cast<std::uint64_t>(st.st_size);
  return fd;
}

std::string read_file(const std::filesystem::path& path, std::uint64_t max_bytes) {
  std::uint64_t size = 0;
  const int fd = open_regular_file(path, size);
  const auto too_large = [&](const std::string& how_much) {
    ::close(fd);
    return Error(fmt::format("{}: {}, more than the {} fmloc reads for this kind of file", path.string(), how_much,
                             byte_count_text(max_bytes)));
  };
  if (size > max_bytes) throw too_large(fmt::format("{} bytes", size));
  std::string bytes;
  try {
    bytes.resize(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    ::close(fd);
    throw Error(fmt::format("{}: {} bytes do not fit in memory", path.string(), size));
  }
  const auto read_some = [&](char* into, std::size_t n) {
    for (;;) {
      const ssize_t got = ::read(fd, into, n);
      if (got >= 0) return static_cast<std::size_t>(got);
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw Error(path.string() + ": read error: " + std::strerror(err));
    }
  };
  // The size fstat gave, then on to the end: a file may grow while read (files in /proc say 0).
  for (std::size_t done = 0; done < bytes.size();) {
    const std::size_t n = read_some(bytes.data() + done, bytes.size() - done);
    if (n == 0) bytes.resize(done);
    done += n;
  }
  char chunk[1 << 16];
  while (const std::size_t n = read_some(chunk, sizeof chunk)) {
    if (n > max_bytes - bytes.size()) throw too_large("more bytes");
    bytes.append(chunk, n);
  }
  ::close(fd);
  return bytes;
}

void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
  write_file_atomic(path, {bytes});
}

void write_all(int fd, std::string_view bytes, const std::filesystem::path& path) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(path.string() + ": write failed: " + std::strerror(n < 0 ? errno : ENOSPC));
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

void sync_folder(const std::filesystem::path& folder) {
  const int fd = ::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && err != EINVAL) throw Error(fmt::format("{}: cannot sync the folder: {}", folder.string(), std::strerror(err)));
}

// An exclusively created temporary beside `path`, every piece written, synced and renamed over
// `path` (replacing a symlink there instead of writing through it).
void write_file_atomic(const std::filesystem::path& path, std::initializer_list<std::string_view> pieces) {
  int fd = -1;
  const std::filesystem::path tmp = create_beside(path, [&](const char* name) {
    fd = ::open(name, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    return fd >= 0;
  });
  // Every failure closes the descriptor and removes the temporary before it throws.
  try {
    for (std::string_view bytes : pieces) write_all(fd, bytes, path);
    if (::fsync(fd) != 0) throw Error(path.string() + ": write failed: " + std::strerror(errno));
    const int rc = ::close(fd);
    fd = -1;
    if (rc != 0) throw Error(path.string() + ": write failed: " + std::strerror(errno));
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
      throw Error(path.string() + ": cannot rename into place: " + std::strerror(errno));
  } catch (...) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  sync_folder(path.parent_path());
}

}  // namespace fmloc
