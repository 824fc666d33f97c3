#include "test_support.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <stdexcept>

#include "io/file_io.hpp"

namespace fmloc::test {

std::filesystem::path clip_testdata() {
  const char* env = std::getenv("FMLOC_SHARED_DIR");
  return std::filesystem::path(env ? env : FMLOC_CONFIGURED_SHARED_DIR) / "testdata" / "clip";
}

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

pid_t spawn_cli(const std::vector<std::string>& args, const std::filesystem::path& out_path,
                const std::filesystem::path& err_path) {
  pid_t pid = ::fork();
  if (pid == 0) {
    int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(err, 2);
    std::vector<char*> argv;
    std::string exe = FMLOC_CLI_PATH;
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

}  // namespace

int start_cli(const std::vector<std::string>& args, const std::filesystem::path& err_path) {
  return spawn_cli(args, "/dev/null", err_path);
}

CommandResult run_cli(const std::vector<std::string>& args) {
  TempDir dir;
  const auto out_path = dir / "stdout", err_path = dir / "stderr";
  const pid_t pid = spawn_cli(args, out_path, err_path);
  int status = 0;
  ::waitpid(pid, &status, 0);
  int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return {code, read_file(out_path), read_file(err_path)};
}

void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

}  // namespace fmloc::test
