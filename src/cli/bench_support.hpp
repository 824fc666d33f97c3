#pragma once
// What the fmloc bench commands share: a temporary folder for the models and maps they write, and
// the process's peak resident memory.
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "fmloc/core.hpp"

namespace fmloc::cli {

// A temporary folder that is removed when the benchmark ends.
struct TempModelDir {
  std::filesystem::path path;
  TempModelDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "fmloc-bench-XXXXXX").string();
    if (!::mkdtemp(pattern.data())) throw Error("cannot create a temporary directory under " + pattern);
    path = pattern;
  }
  ~TempModelDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

// The most memory the process has had resident so far, in MB (10⁶ bytes).
inline double peak_rss_mb() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss * 1024.0 / 1e6;  // Linux gives KiB
}

}  // namespace fmloc::cli
