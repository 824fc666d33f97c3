#include "test_support.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <stdexcept>

#include "fmloc/core.hpp"

namespace fmloc::test {

std::filesystem::path testdata(const std::string& name) {
  const char* env = std::getenv("FMLOC_SHARED_DIR");
  return std::filesystem::path(env ? env : FMLOC_CONFIGURED_SHARED_DIR) / "testdata" / name;
}

std::filesystem::path clip_testdata() { return testdata("clip"); }

std::filesystem::path repo_data_dir() { return FMLOC_REPO_DATA_DIR; }

TempDir::TempDir() {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() /
          ("fmloc-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

namespace {

// Every test process has an answer cache of its own (the command line's per-user cache lives under
// XDG_CACHE_HOME), so that no run sees answers another left there; and the synthetic world is a
// model like any other (fmloc_sim registers it), for the API tests as for the command line.
struct ProcessSetup {
  TempDir cache;
  ProcessSetup() {
    ::setenv("XDG_CACHE_HOME", cache.path().c_str(), 1);
  }
} process_setup;

// Everything the child needs is built before fork: a test may have server threads running, and
// a child that allocates after fork can deadlock on a lock one of them held.
// file_size_limit: RLIMIT_FSIZE of the child in bytes (0: none), as `prlimit --fsize` sets it.
pid_t spawn_cli(const std::vector<std::string>& args, const std::filesystem::path& out_path,
                const std::filesystem::path& err_path, rlim_t file_size_limit = 0) {
  std::string exe = FMLOC_CLI_PATH;
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  argv.push_back(exe.data());
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_file = out_path.string(), err_file = err_path.string();
  pid_t pid = ::fork();
  if (pid == 0) {
    int out = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int err = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(err, 2);
    if (file_size_limit > 0) {
      const rlimit limit{file_size_limit, file_size_limit};
      ::setrlimit(RLIMIT_FSIZE, &limit);
    }
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

}  // namespace

int start_cli(const std::vector<std::string>& args, const std::filesystem::path& err_path) {
  return spawn_cli(args, "/dev/null", err_path);
}

CommandResult run_cli(const std::vector<std::string>& args, std::uint64_t file_size_limit) {
  TempDir dir;
  const auto out_path = dir / "stdout", err_path = dir / "stderr";
  const pid_t pid = spawn_cli(args, out_path, err_path, file_size_limit);
  int status = 0;
  ::waitpid(pid, &status, 0);
  int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return {code, read_file(out_path), read_file(err_path)};
}

void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  if (!(out << bytes) || !out.flush()) throw std::runtime_error("cannot write " + path.string());
}

void copy_file(const std::filesystem::path& from, const std::filesystem::path& to) {
  namespace fs = std::filesystem;
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  fs::permissions(to, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::add);
}

void write_photo_sequences(const std::filesystem::path& dir, int copies, const std::string& last_query_room) {
  namespace fs = std::filesystem;
  const fs::path images = clip_testdata() / "images";
  fs::create_directories(dir / "ref");
  fs::create_directories(dir / "query");
  std::string poses = "image,tx,ty,tz,qx,qy,qz,qw,room\n";
  int x = 0;
  for (int c = 0; c < copies; ++c)
    for (const char* image : {"pillow_flower.jpg", "pillow_hopper.jpg", "pillow_dogs_progressive.jpg", "vpr_q1.jpg",
                              "pillow_transparent_rgba.png"}) {
      const std::string name = (copies > 1 ? std::to_string(c) + "_" : "") + image;
      test::copy_file(images / image, dir / "ref" / name);
      const std::string room = x % 2 ? "office" : "kitchen";
      poses += name + "," + std::to_string(x++) + ",0,0,0,0,0,1," + room + "\n";
    }
  write_bytes(dir / "ref" / "poses.csv", poses);
  for (const char* image : {"pillow_hopper_gray.jpg", "derived_crop_235x224.png", "vpr_q3_portrait.jpg"})
    test::copy_file(images / image, dir / "query" / image);
  write_bytes(dir / "query" / "poses.csv",
              "image,tx,ty,tz,qx,qy,qz,qw,room\n"
              "pillow_hopper_gray.jpg,1.2,0,0,0,0,0,1,office\n"
              "derived_crop_235x224.png,0.5,0,0,0,0,0,1,kitchen\n"
              "vpr_q3_portrait.jpg,3.1,0,0,0,0,0,1," + last_query_room + "\n");
}

void run_sql(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* handle = nullptr;
  if (sqlite3_open(db.c_str(), &handle) != SQLITE_OK) throw std::runtime_error("cannot open " + db.string());
  char* message = nullptr;
  const int rc = sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, &message);
  const std::string error = message ? message : "";
  sqlite3_free(message);
  sqlite3_close(handle);
  if (rc != SQLITE_OK) throw std::runtime_error(db.string() + ": " + error);
}

std::string query_text(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* handle = nullptr;
  if (sqlite3_open(db.c_str(), &handle) != SQLITE_OK) throw std::runtime_error("cannot open " + db.string());
  sqlite3_stmt* statement = nullptr;
  std::string text;
  bool found = false;
  if (sqlite3_prepare_v2(handle, sql.c_str(), -1, &statement, nullptr) == SQLITE_OK && sqlite3_step(statement) == SQLITE_ROW) {
    const unsigned char* value = sqlite3_column_text(statement, 0);
    text = value ? reinterpret_cast<const char*>(value) : "";
    found = true;
  }
  sqlite3_finalize(statement);
  sqlite3_close(handle);
  if (!found) throw std::runtime_error(db.string() + ": no row for " + sql);
  return text;
}

std::string map_setting(const std::filesystem::path& map, const std::string& key) {
  return query_text(map, "SELECT value FROM settings WHERE key = '" + key + "'");
}

void set_map_setting(const std::filesystem::path& map, const std::string& key, const std::string& value) {
  std::string quoted;
  for (const char c : value) quoted += c == '\'' ? std::string("''") : std::string(1, c);
  run_sql(map, "UPDATE settings SET value = '" + quoted + "' WHERE key = '" + key + "'");
}

}  // namespace fmloc::test
