// fmloc map build --shard and fmloc map merge: the parts of a sharded build merge into the map one
// build gives, and parts that do not belong together are refused.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

const std::vector<std::string> kCommon = {"--batch-size", "2", "--threads", "1"};

std::vector<std::string> build_args(const fs::path& sequence, const fs::path& map, std::vector<std::string> extra) {
  std::vector<std::string> args = {"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(),
                                   "--sequence", sequence.string(), "--out", map.string()};
  args.insert(args.end(), kCommon.begin(), kCommon.end());
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

void build(const fs::path& sequence, const fs::path& map, std::vector<std::string> extra = {}) {
  const auto result = run_cli(build_args(sequence, map, std::move(extra)));
  ASSERT_EQ(result.exit_code, 0) << result.err;
}

std::string export_of(const fs::path& map) {
  const fs::path csv = map.string() + ".csv";
  const auto result = run_cli({"map", "export", map.string(), "--out", csv.string()});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return read_file(csv);
}

std::string localize(const fs::path& dir, const fs::path& map) {
  const fs::path out = map.string() + ".results.csv";
  const auto result = run_cli({"localize", "--map", map.string(), "--sequence", (dir / "query").string(), "--out",
                               out.string()});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return read_file(out);
}

test::CommandResult merge(const fs::path& out, const std::vector<fs::path>& parts, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"map", "merge", "--out", out.string()};
  for (const fs::path& part : parts) args.push_back(part.string());
  args.insert(args.end(), extra.begin(), extra.end());
  return run_cli(args);
}

void expect_refused(const test::CommandResult& result, const std::string& wanted) {
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.err.find(wanted), std::string::npos) << result.err;
}

// Slurm's array variables for one test, unset again after it.
class SlurmArray {
 public:
  SlurmArray(const char* id, const char* min, const char* max, const char* step, const char* count) {
    set("SLURM_ARRAY_TASK_ID", id);
    set("SLURM_ARRAY_TASK_MIN", min);
    set("SLURM_ARRAY_TASK_MAX", max);
    set("SLURM_ARRAY_TASK_STEP", step);
    set("SLURM_ARRAY_TASK_COUNT", count);
  }
  ~SlurmArray() {
    for (const char* name : {"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX",
                             "SLURM_ARRAY_TASK_STEP", "SLURM_ARRAY_TASK_COUNT"})
      ::unsetenv(name);
  }

 private:
  static void set(const char* name, const char* value) {
    if (value) ::setenv(name, value, 1);
  }
};

// Three parts, one of them killed mid-build and resumed, one from Slurm's variables (a task of
// --array=5-7), merge into the map of one build: the same export and the same localization.
TEST(CliShards, MergedPartsGiveTheMapOfOneBuild) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path(), 4);  // 20 frames
  const fs::path ref = dir / "ref", whole = dir / "whole.sqlite";
  build(ref, whole);

  const fs::path part0 = dir / "part0.sqlite", part1 = dir / "part1.sqlite", part2 = dir / "part2.sqlite";
  build(ref, part0, {"--shard", "0/3"});
  // Part 1 killed once it has stored its first batch, then resumed.
  ::setenv("FMLOC_PROGRESS_INTERVAL", "0", 1);
  const fs::path progress = dir / "progress.txt";
  const int pid = test::start_cli(build_args(ref, part1, {"--shard", "1/3"}), progress);
  for (int waited_ms = 0; waited_ms < 60'000; waited_ms += 5) {
    if (fs::exists(progress) && read_file(progress).find("map build: 2/") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  ::unsetenv("FMLOC_PROGRESS_INTERVAL");
  const auto resumed = run_cli(build_args(ref, part1, {"--shard", "1/3"}));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(resumed.err.find(" 0 already described"), std::string::npos) << resumed.err;
  {
    const SlurmArray task("7", "5", "7", "1", "3");
    build(ref, part2, {"--shard", "auto"});
  }
  EXPECT_EQ(test::map_setting(part2, "shard"), "2/3");

  const fs::path merged = dir / "merged.sqlite";
  const auto done = merge(merged, {part2, part0, part1});  // in any order
  ASSERT_EQ(done.exit_code, 0) << done.err;
  EXPECT_NE(done.err.find("20 frames from 3 parts of 3 shards"), std::string::npos) << done.err;
  EXPECT_EQ(export_of(merged), export_of(whole));
  EXPECT_EQ(localize(dir.path(), merged), localize(dir.path(), whole));
  // map info too, but for its first line (the file).
  const auto info_after_file = [](const fs::path& map) {
    const std::string out = run_cli({"map", "info", map.string()}).out;
    return out.substr(out.find('\n'));
  };
  EXPECT_EQ(info_after_file(merged), info_after_file(whole));
}

TEST(CliShards, RefusesPartsThatDoNotMakeOneMap) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path(), 2);  // 10 frames
  const fs::path ref = dir / "ref";
  std::vector<fs::path> parts;
  for (int k = 0; k < 3; ++k) {
    parts.push_back(dir / ("part" + std::to_string(k) + ".sqlite"));
    build(ref, parts.back(), {"--shard", std::to_string(k) + "/3"});
  }
  const fs::path out = dir / "merged.sqlite";

  // Missing: refused, or merged without it when allowed.
  expect_refused(merge(out, {parts[0], parts[2]}), "1 of the 3 shards is missing: 1/3 (--allow-missing merges the others)");
  EXPECT_FALSE(fs::exists(out));
  const auto partial = merge(out, {parts[0], parts[2]}, {"--allow-missing"});
  ASSERT_EQ(partial.exit_code, 0) << partial.err;
  EXPECT_NE(partial.err.find("without 1/3"), std::string::npos) << partial.err;
  fs::remove(out);

  // Overlapping: one shard twice.
  const fs::path copy = dir / "copy.sqlite";
  fs::copy_file(parts[1], copy);
  expect_refused(merge(out, {parts[0], parts[1], copy, parts[2]}), "are both shard 1/3");
  // A shard record someone changed is refused, naming the setting.
  test::set_map_setting(copy, "shard_positions", "[3, 1]");
  expect_refused(merge(out, {parts[0], copy, parts[2]}), "setting 'shard_positions': entry 1 (1) is not ascending");
  test::set_map_setting(copy, "shard", "4/3");
  expect_refused(merge(out, {parts[0], copy, parts[2]}), "setting 'shard' is '4/3', not K/N with 0 <= K < N");

  // Mismatched settings, shard counts, sequences and sequence options.
  const fs::path other_top_k = dir / "top_k.sqlite";
  build(ref, other_top_k, {"--shard", "1/3", "--top-k", "6"});
  expect_refused(merge(out, {parts[0], other_top_k, parts[2]}), "top_k differs: ");
  const fs::path other_count = dir / "count.sqlite";
  build(ref, other_count, {"--shard", "1/2"});
  expect_refused(merge(out, {parts[0], other_count, parts[2]}), "shard count differs");
  test::TempDir other;
  test::write_photo_sequences(other.path(), 3);
  const fs::path other_sequence = dir / "sequence.sqlite";
  build(other.path() / "ref", other_sequence, {"--shard", "1/3"});
  expect_refused(merge(out, {parts[0], other_sequence, parts[2]}), "frame list differs");
  const fs::path other_options = dir / "options.sqlite";
  build(ref, other_options, {"--shard", "1/3", "--skip-unposed"});
  expect_refused(merge(out, {parts[0], other_options, parts[2]}), "sequence options differs");
  const fs::path no_features = dir / "no_features.sqlite";
  build(ref, no_features, {"--shard", "1/3", "--no-local-features"});
  expect_refused(merge(out, {parts[0], no_features, parts[2]}), "local features differs");

  // Not parts, or not finished ones.
  const fs::path whole = dir / "whole.sqlite";
  build(ref, whole);
  expect_refused(merge(out, {whole}), "not a map part (it was built without --shard)");
  test::run_sql(parts[2], "UPDATE frames SET image_embedding = NULL, cosines = NULL, room = NULL, room_candidates = NULL "
                          "WHERE position = 0");
  expect_refused(merge(out, parts), "shard 2/3 is unfinished");
  EXPECT_FALSE(fs::exists(out));

  // A part resumed as another shard.
  expect_refused(run_cli(build_args(ref, parts[0], {"--shard", "0/4"})), "--shard");
}

TEST(CliShards, ShardFlagsAreChecked) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const fs::path map = dir / "map.sqlite";
  expect_refused(run_cli(build_args(dir / "ref", map, {"--shard", "3/3"})), "'3/3' is not K/N with 0 <= K < N");
  expect_refused(run_cli(build_args(dir / "ref", map, {"--shard", "auto"})),
                 "not a task of a Slurm job array (SLURM_ARRAY_TASK_ID is unset");
  {
    const SlurmArray task("3", "1", "7", nullptr, "3");  // --array=1,3,7
    expect_refused(run_cli(build_args(dir / "ref", map, {"--shard", "auto"})),
                   "not one contiguous range of tasks (SLURM_ARRAY_TASK_ID=3, SLURM_ARRAY_TASK_MIN=1, "
                   "SLURM_ARRAY_TASK_MAX=7, SLURM_ARRAY_TASK_STEP=(unset), SLURM_ARRAY_TASK_COUNT=3)");
  }
  expect_refused(merge(dir / "out.sqlite", {}), "expected the map parts");
}

}  // namespace
}  // namespace fmloc
