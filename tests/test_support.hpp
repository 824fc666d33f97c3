#pragma once
// Helpers shared by the tests: where the reference data lives, scratch folders, running the CLI.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "fmloc/core.hpp"

namespace fmloc::test {

// <shared>/testdata/NAME: $FMLOC_SHARED_DIR if set (ctest sets it), else the folder CMake was configured with.
std::filesystem::path testdata(const std::string& name);
std::filesystem::path clip_testdata();  // testdata("clip")
std::filesystem::path repo_data_dir();

// A fresh empty folder under the system temp dir, removed when the object goes.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code;
  std::string out, err;
};
// Runs the fmloc executable with the given arguments (no shell), capturing stdout and stderr;
// with file_size_limit, no file it writes may grow past that many bytes (a full disk, for fmloc).
CommandResult run_cli(const std::vector<std::string>& args, std::uint64_t file_size_limit = 0);
// Starts the fmloc executable with stdout discarded and stderr written to err_path; returns its
// process id.
int start_cli(const std::vector<std::string>& args, const std::filesystem::path& err_path = "/dev/null");

// Throws when the file cannot be written.
void write_bytes(const std::filesystem::path& path, const std::string& bytes);
// Copies a file (over an existing one) and makes the copy writable by its owner: the shared test
// data is read-only, and tests that run as a normal user change their copies.
void copy_file(const std::filesystem::path& from, const std::filesystem::path& to);

// dir/ref: the shared photographs flower, hopper, dogs, vpr_q1 and transparent_rgba (repeated
// `copies` times under names prefixed "<copy>_") in poses.csv on a line one metre apart, rooms
// kitchen and office in turn; dir/query: hopper_gray (office), derived_crop (kitchen) and
// vpr_q3_portrait (room last_query_room) near them.
void write_photo_sequences(const std::filesystem::path& dir, int copies = 1,
                           const std::string& last_query_room = "office");

// SQL on a database file of the tests' own making, through a plain SQLite connection (no fmloc
// in between): to tamper with a map as someone else might. Throws std::runtime_error on failure.
void run_sql(const std::filesystem::path& db, const std::string& sql);
std::string query_text(const std::filesystem::path& db, const std::string& sql);  // the first column of the first row
std::string map_setting(const std::filesystem::path& map, const std::string& key);
void set_map_setting(const std::filesystem::path& map, const std::string& key, const std::string& value);

// The message of the fmloc::Error that f throws, or "(no error)" when it throws none.
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace fmloc::test
