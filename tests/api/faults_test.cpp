// Faults while fmloc writes a map: a full disk, a kill in the middle of adding labels, a corrupted
// page, a second writer. In every case no data already in the map is lost.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "fmloc/core.hpp"
#include "fmloc/fmloc.hpp"
#include "map/map_store.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

std::string model_dir() { return (test::clip_testdata() / "tiny-a").string(); }

std::vector<std::string> build_args(const fs::path& dir, const fs::path& map) {
  return {"map", "build", "--model", model_dir(), "--sequence", (dir / "ref").string(), "--out", map.string(),
          "--batch-size", "2", "--threads", "1"};
}

std::string export_of(const fs::path& map) {
  const fs::path csv = map.string() + ".csv";
  export_map(map, csv);
  return read_file(csv);
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

class Faults : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    test::write_photo_sequences(dir_->path(), 8);  // 40 frames
    ASSERT_EQ(run_cli(build_args(dir_->path(), whole())).exit_code, 0);
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path whole() { return dir_->path() / "whole.fmloc"; }

  static test::TempDir* dir_;
};

test::TempDir* Faults::dir_ = nullptr;

// The disk fills up during a build (a file-size limit stands in for it): one clear error, the map
// still opens with the frames finished before, and the same build resumes once there is room.
TEST_F(Faults, AFullDiskStopsTheBuildWhichResumesLater) {
  const fs::path map = dir_->path() / "full.fmloc";
  const auto full = run_cli(build_args(dir_->path(), map), 400'000);
  EXPECT_EQ(full.exit_code, 1) << full.err;
  EXPECT_TRUE(contains(full.err, "fmloc map: error: " + map.string())) << full.err;
  EXPECT_TRUE(contains(full.err, "File too large") || contains(full.err, "disk full")) << full.err;
  const MapInfo partial = map_info(map);
  EXPECT_GT(partial.described, 0);
  EXPECT_LT(partial.described, 40);
  const auto resumed = run_cli(build_args(dir_->path(), map));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(export_of(map), export_of(whole()));
}

// Killed at any moment of add-labels, the map opens with the old label list or the new one,
// never half of it.
TEST_F(Faults, AKilledAddLabelsLeavesTheOldOrTheNewLabels) {
  std::string labels;
  for (int i = 0; i < 300; ++i) labels += "thing number " + std::to_string(i) + "\n";
  test::write_bytes(dir_->path() / "more.txt", labels);
  const std::size_t before = Map::open(whole()).labels().size();
  int old_seen = 0, new_seen = 0;
  for (const int delay_ms : {0, 20, 50, 100, 200, 400, 800}) {
    const fs::path map = dir_->path() / "labels.fmloc";
    fs::copy_file(whole(), map, fs::copy_options::overwrite_existing);
    const int pid = test::start_cli({"map", "add-labels", map.string(), (dir_->path() / "more.txt").string()});
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    // A killed writer may leave a journal: the next writer rolls it back, readers refuse until then.
    MapStore::open(map, MapStore::Mode::ReadWrite);
    const std::size_t after = Map::open(map).labels().size();
    EXPECT_TRUE(after == before || after == before + 300) << after << " labels after a kill at " << delay_ms << " ms";
    old_seen += after == before;
    new_seen += after == before + 300;
    export_of(map);  // every frame's cosines fit the label list
  }
  std::printf("add-labels killed 7 times: the old labels %d times, the new ones %d times\n", old_seen, new_seen);
}

TEST_F(Faults, ACorruptedPageIsOneClearError) {
  const fs::path map = dir_->path() / "corrupt.fmloc";
  fs::copy_file(whole(), map, fs::copy_options::overwrite_existing);
  const auto size = fs::file_size(map);
  const std::uint64_t page = std::stoull(test::query_text(map, "PRAGMA page_size"));
  ASSERT_GT(size, 4 * page);
  {
    // The headers of the pages after the first: what SQLite's b-trees are made of.
    std::fstream file(map, std::ios::in | std::ios::out | std::ios::binary);
    const std::string garbage(64, '\xA5');
    for (std::uint64_t at = page; at < size; at += page) {
      file.seekp(static_cast<std::streamoff>(at));
      file.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
    }
  }
  const auto info = run_cli({"map", "export", map.string(), "--out", (dir_->path() / "corrupt.csv").string()});
  EXPECT_EQ(info.exit_code, 1) << info.err;
  EXPECT_TRUE(info.err.starts_with("fmloc map: error: " + map.string() + ": ")) << info.err;
  EXPECT_EQ(std::count(info.err.begin(), info.err.end(), '\n'), 1) << info.err;
}

// A second build of the map while one runs refuses at once, naming the lock and its holder, and
// the first one's map is the one an uninterrupted build gives.
TEST_F(Faults, ASecondWriterRefusesWhileABuildRuns) {
  const fs::path map = dir_->path() / "two.fmloc", progress = dir_->path() / "progress.txt";
  ::setenv("FMLOC_PROGRESS_INTERVAL", "0", 1);
  const int first = test::start_cli(build_args(dir_->path(), map), progress);
  for (int waited_ms = 0; waited_ms < 60'000; waited_ms += 5) {
    if (fs::exists(progress) && contains(read_file(progress), "map build: 2/40")) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto second = run_cli(build_args(dir_->path(), map));
  ::unsetenv("FMLOC_PROGRESS_INTERVAL");
  int status = 0;
  ::waitpid(first, &status, 0);
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_TRUE(contains(second.err, map.string() + ": another fmloc is writing this map (process " +
                                       std::to_string(first) + ", lock " + map.string() + ".lock)"))
      << second.err;
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_file(progress);
  EXPECT_EQ(export_of(map), export_of(whole()));
}

}  // namespace
}  // namespace fmloc
