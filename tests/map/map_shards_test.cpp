#include "map/map_shards.hpp"

#include <gtest/gtest.h>

#include <map>
#include <string>

#include "test_support.hpp"

namespace fmloc {
namespace {

using Environment = std::map<std::string, std::string>;

ShardChoice slurm(const Environment& env) {
  return parse_shard("auto", "--shard", [&](const char* name) -> const char* {
    const auto found = env.find(name);
    return found == env.end() ? nullptr : found->second.c_str();
  });
}

TEST(MapShards, ParsesKOfN) {
  const ShardChoice none = parse_shard("", "--shard");
  EXPECT_EQ(none.count, 0);
  const ShardChoice two = parse_shard("2/5", "--shard");
  EXPECT_EQ(two.index, 2);
  EXPECT_EQ(two.count, 5);
  for (const char* bad : {"5/5", "-1/5", "1/0", "1", "1/", "/3", "a/3", "1/3x", " 1/3", "1/9999999"})
    EXPECT_NE(test::error_of([&] { parse_shard(bad, "--shard"); }).find("is not K/N with 0 <= K < N"), std::string::npos)
        << bad;
}

TEST(MapShards, AutoReadsSlurmsArrayVariables) {
  // --array=0-3
  ShardChoice s = slurm({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_MIN", "0"}, {"SLURM_ARRAY_TASK_MAX", "3"},
                         {"SLURM_ARRAY_TASK_STEP", "1"}, {"SLURM_ARRAY_TASK_COUNT", "4"}});
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 4);
  // --array=10-30:10, the step given; and without a step or a maximum.
  s = slurm({{"SLURM_ARRAY_TASK_ID", "30"}, {"SLURM_ARRAY_TASK_MIN", "10"}, {"SLURM_ARRAY_TASK_MAX", "30"},
             {"SLURM_ARRAY_TASK_STEP", "10"}, {"SLURM_ARRAY_TASK_COUNT", "3"}});
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 3);
  s = slurm({{"SLURM_ARRAY_TASK_ID", "6"}, {"SLURM_ARRAY_TASK_MIN", "5"}, {"SLURM_ARRAY_TASK_COUNT", "2"}});
  EXPECT_EQ(s.index, 1);
  EXPECT_EQ(s.count, 2);
  // --array=1,3,7 and --array=0-6:3 with a task off the step: not one range.
  const std::string list = test::error_of([] {
    slurm({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_MAX", "7"},
           {"SLURM_ARRAY_TASK_COUNT", "3"}});
  });
  EXPECT_NE(list.find("not one contiguous range"), std::string::npos) << list;
  EXPECT_NE(list.find("SLURM_ARRAY_TASK_STEP=(unset)"), std::string::npos) << list;
  const std::string off_step = test::error_of([] {
    slurm({{"SLURM_ARRAY_TASK_ID", "4"}, {"SLURM_ARRAY_TASK_MIN", "0"}, {"SLURM_ARRAY_TASK_MAX", "6"},
           {"SLURM_ARRAY_TASK_STEP", "3"}, {"SLURM_ARRAY_TASK_COUNT", "3"}});
  });
  EXPECT_NE(off_step.find("not one contiguous range"), std::string::npos) << off_step;
  EXPECT_NE(test::error_of([] { slurm({{"SLURM_ARRAY_TASK_ID", "1"}}); }).find("SLURM_ARRAY_TASK_MIN is unset"),
            std::string::npos);
  EXPECT_NE(test::error_of([] {
              slurm({{"SLURM_ARRAY_TASK_ID", "x"}, {"SLURM_ARRAY_TASK_MIN", "0"}, {"SLURM_ARRAY_TASK_COUNT", "2"}});
            }).find("SLURM_ARRAY_TASK_ID is 'x', not a whole number"),
            std::string::npos);
}

// The shard of a frame depends on its name alone, and the shards share the frames out evenly.
TEST(MapShards, ShardsAreFixedByNameAndEven) {
  EXPECT_EQ(shard_of("frame_000001.png", 7), shard_of("frame_000001.png", 7));
  std::vector<int> counts(4);
  for (int i = 0; i < 4000; ++i) ++counts[shard_of("frame_" + std::to_string(i) + ".png", 4)];
  for (const int c : counts) EXPECT_NEAR(c, 1000, 150);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(shard_of(std::to_string(i), 1), 0);
}

}  // namespace
}  // namespace fmloc
