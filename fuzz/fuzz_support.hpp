#pragma once
// What every fuzz target shares. fmloc::Error (Cancelled included) is how fmloc answers bad input,
// so it is the expected outcome; any other exception, a broken property (FUZZ_CHECK), a crash, a
// sanitizer report, a hang past -timeout or memory past -rss_limit_mb is a finding.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <string_view>
#include <typeinfo>
#include <unistd.h>

#include "fmloc/core.hpp"

namespace fmloc::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "fmloc fuzz finding: %s\n", what.c_str());
  std::abort();  // libFuzzer saves the input as crash-*
}

#define FUZZ_CHECK(condition) \
  ((condition) ? void() : ::fmloc::fuzz::finding(std::string(__FILE__ ":") + std::to_string(__LINE__) + ": " #condition))

// Runs one input's work: a fmloc::Error ends it quietly, anything else thrown is a finding.
template <typename Work>
int run(Work work) {
  try {
    work();
  } catch (const Error&) {
  } catch (const std::exception& e) {
    finding(std::string("uncaught ") + typeid(e).name() + ": " + e.what());
  }
  return 0;
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// A folder of this process's own for the files a target hands to file-reading functions, removed
// when the process exits normally.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d = std::filesystem::temp_directory_path() / ("fmloc-fuzz-" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    std::atexit([] { std::error_code ec; std::filesystem::remove_all(scratch_dir(), ec); });
    return d;
  }();
  return dir;
}

// Writes bytes to scratch_dir()/name (replacing it) and returns its path.
inline std::filesystem::path scratch_file(const std::string& name, std::string_view bytes) {
  const std::filesystem::path path = scratch_dir() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

}  // namespace fmloc::fuzz
