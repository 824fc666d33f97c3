// The per-user answer cache: opened at the first answer a server is needed for, a warning (not an
// error) when it cannot be created, and a relative XDG_CACHE_HOME ignored as the XDG spec says.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "fmloc/fmloc.hpp"
#include "sim/synthetic.hpp"
#include "map/answer_cache.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

// Sets an environment variable (nullopt: unsets it) for the scope, then restores it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, std::optional<std::string> value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) ::setenv(name, value->c_str(), 1);
    else ::unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// The warnings of the scope.
class CapturedWarnings {
 public:
  CapturedWarnings() {
    set_log_callback([this](LogLevel, std::string_view m) { messages.emplace_back(m); });
  }
  ~CapturedWarnings() { set_log_callback({}); }
  std::vector<std::string> messages;
};

// A synthetic map and its query sequence in dir (no server: rooms and labels from the simulator).
std::string synthetic_map(const fs::path& dir) {
  write_synthetic_sequences(synthetic_world(kSyntheticModel), dir);
  const std::string map = (dir / "map.sqlite").string();
  const auto built = run_cli({"map", "build", "--model", kSyntheticModel, "--sequence", (dir / "reference").string(),
                              "--out", map});
  EXPECT_EQ(built.exit_code, 0) << built.err;
  return map;
}

TEST(AnswerCache, LocalizeSucceedsWhenTheCacheCannotBeCreated) {
  test::TempDir dir;
  const std::string map = synthetic_map(dir.path());
  test::write_bytes(dir / "file", "a regular file: no folder can be made under it, by root neither\n");
  for (const auto& [home, xdg] : {std::pair<std::optional<std::string>, std::optional<std::string>>{
                                      (dir / "file" / "home").string(), std::nullopt},
                                  {(dir / "home").string(), (dir / "file" / "cache").string()},
                                  {std::nullopt, std::nullopt}}) {
    const ScopedEnv h("HOME", home), x("XDG_CACHE_HOME", xdg);
    const auto run = run_cli({"localize", "--map", map, "--sequence", (dir / "query").string(), "--out",
                              (dir / "results.csv").string()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(run.err.find("unable to open"), std::string::npos) << run.err;
    EXPECT_EQ(run.err.find("warning"), std::string::npos) << run.err;  // the cache was never needed
  }
  EXPECT_FALSE(fs::exists(dir / "home"));
}

TEST(AnswerCache, RelativeXdgCacheHomeIsIgnoredWithAWarning) {
  test::TempDir dir;
  const std::string map = synthetic_map(dir.path());
  fs::create_directories(dir / "cwd");
  const fs::path before = fs::current_path();
  fs::current_path(dir / "cwd");
  const ScopedEnv h("HOME", (dir / "home").string()), x("XDG_CACHE_HOME", "relative-cache");
  const auto run = run_cli({"localize", "--map", map, "--sequence", (dir / "query").string(), "--out",
                            (dir / "results.csv").string()});
  fs::current_path(before);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("fmloc: warning: XDG_CACHE_HOME=relative-cache is not an absolute path and is ignored"),
            std::string::npos)
      << run.err;
  EXPECT_TRUE(fs::is_empty(dir / "cwd"));
  // In the library: ~/.cache instead, with the warning.
  CapturedWarnings warnings;
  EXPECT_EQ(user_answer_cache(), dir / "home" / ".cache" / "fmloc" / "answers.sqlite");
  ASSERT_EQ(warnings.messages.size(), 1u);
  const ScopedEnv absolute("XDG_CACHE_HOME", (dir / "xdg").string());
  EXPECT_EQ(user_answer_cache(), dir / "xdg" / "fmloc" / "answers.sqlite");
  EXPECT_EQ(warnings.messages.size(), 1u);
}

TEST(AnswerCache, OneThatCannotBeCreatedWarnsOnceAndKeepsAnswersInMemory) {
  test::TempDir dir;
  test::write_bytes(dir / "file", "x");
  CapturedWarnings warnings;
  const std::unique_ptr<AnswerCache> cache = open_answer_cache(dir / "file" / "fmloc" / "answers.sqlite");
  EXPECT_TRUE(warnings.messages.empty());  // nothing is opened before an answer is needed
  EXPECT_EQ(cache->get("key"), std::nullopt);
  cache->put("key", "answer");
  EXPECT_EQ(cache->get("key"), "answer");
  ASSERT_EQ(warnings.messages.size(), 1u);
  EXPECT_NE(warnings.messages[0].find("the answer cache cannot be created"), std::string::npos) << warnings.messages[0];
  EXPECT_NE(warnings.messages[0].find("will not be kept for the next run"), std::string::npos);
  // A cache that can be created is created at the first answer, and keeps it.
  const fs::path file = dir / "cache" / "answers.sqlite";
  open_answer_cache(file)->put("key", "kept");
  EXPECT_EQ(open_answer_cache(file)->get("key"), "kept");
  // A file that is not a cache stays an error.
  test::write_bytes(dir / "not-a-cache", "not sqlite at all, and long enough to be read as a header............");
  EXPECT_FALSE(test::error_of([&] { open_answer_cache(dir / "not-a-cache")->get("key"); }).empty());
}

}  // namespace
}  // namespace fmloc
