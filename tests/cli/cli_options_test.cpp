// The command line made from the options tables: each default shown in --help is the struct's
// initializer, every flag is a TOML key, errors name flags, and docs/cli.md is current.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "fmloc/align.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/hub.hpp"
#include "fmloc/landmarks.hpp"
#include "fmloc/options.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "fmloc/report.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::run_cli;

std::string help_of(const std::vector<std::string>& command) {
  std::vector<std::string> args = command;
  args.push_back("--help");
  const test::CommandResult r = run_cli(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

// The lines of one flag in a --help text: its own and its continuation lines.
std::string flag_block(const std::string& help, const std::string& flag) {
  std::istringstream in(help);
  std::string block;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    const bool starts_flag = line.starts_with("  --");
    if (starts_flag) inside = line.starts_with("  --" + flag + " ") || line == "  --" + flag;
    else if (!line.starts_with("     ")) inside = false;
    if (inside) block += line + "\n";
  }
  return block;
}

// Every row of Options' table that has a flag appears in the command's help, with the struct's
// initializer (or the row's words for it) as its default.
template <class Options>
void expect_defaults_in_help(const std::vector<std::string>& command, const Options& defaults = {}) {
  const std::string help = help_of(command);
  for (const auto& row : option_table<Options>().rows) {
    if (row.flag.empty()) continue;
    const std::string block = flag_block(help, row.flag);
    SCOPED_TRACE(fmt::format("{} --{}", fmt::join(command, " "), row.flag));
    if (block.empty()) continue;  // a row the command does not take
    std::string expected;
    if (!row.default_help.empty()) expected = "(default: " + row.default_help + ")";
    else if (row.type != OptionType::Flag && !show_option(row.get(defaults)).empty())
      expected = "(default " + (row.value == "TEXT" ? "\"" + show_option(row.get(defaults)) + "\"" : show_option(row.get(defaults))) + ")";
    if (expected.empty()) EXPECT_EQ(block.find("(default"), std::string::npos) << block;
    else EXPECT_NE(block.find(expected), std::string::npos) << "expected " << expected << " in\n" << block;
  }
}

TEST(CliOptions, HelpShowsTheStructsDefaults) {
  expect_defaults_in_help<MapBuildOptions>({"map", "build"});
  expect_defaults_in_help<AddLabelsOptions>({"map", "add-labels"});
  expect_defaults_in_help<LocalizerOptions>({"localize"});
  expect_defaults_in_help<TrajectoryOptions>({"localize"});
  expect_defaults_in_help<LocalizerOptions>({"eval"});
  expect_defaults_in_help<CompareOptions>({"eval"});
  expect_defaults_in_help<LocalizerOptions>({"landmarks", "learn"});
  expect_defaults_in_help<LandmarkOptions>({"landmarks", "learn"});
  expect_defaults_in_help<AlignOptions>({"align"});
  expect_defaults_in_help<PatchNetVladMatchOptions>({"patchnetvlad", "match"});
  expect_defaults_in_help<LabelSuggestOptions>({"labels", "suggest"});
  expect_defaults_in_help<PullOptions>({"models", "pull"});
  expect_defaults_in_help<ReportOptions>({"report"});
  expect_defaults_in_help<ClipOptions>({"embed"});
  // A changed default would show: θ's is the paper's 0.75, typed once.
  EXPECT_NE(flag_block(help_of({"map", "build"}), "theta").find("(default 0.75)"), std::string::npos);
}

TEST(CliOptions, EveryFlagOfTheTablesIsAConfigKey) {
  test::TempDir dir;
  std::string toml;
  for (const auto& row : option_table<LocalizerOptions>().rows) {
    if (row.flag.empty() || flag_block(help_of({"localize"}), row.flag).empty()) continue;
    toml += fmt::format("{} = {}\n", row.flag, row.type == OptionType::Flag ? "true" : "\"x\"");
  }
  test::write_bytes(dir / "all.toml", toml);
  const test::CommandResult all = run_cli({"localize", "--config", (dir / "all.toml").string(), "--help"});
  EXPECT_EQ(all.exit_code, 0) << all.err;
  test::write_bytes(dir / "other.toml", "top_n = 3\n");  // the field's name is not the key
  const test::CommandResult other = run_cli({"localize", "--config", (dir / "other.toml").string(), "--help"});
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_NE(other.err.find("unknown key 'top_n'"), std::string::npos) << other.err;
}

TEST(CliOptions, AConfigThatIsNotAFileIsOneClearError) {
  test::TempDir dir;
  for (const std::string config : {dir.path().string(), std::string("/dev/zero")}) {
    const test::CommandResult r = run_cli({"localize", "--config", config, "--help"});
    EXPECT_EQ(r.exit_code, 1) << config;  // was read as an empty config
    EXPECT_NE(r.err.find(config), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("not a regular file"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

TEST(CliOptions, ErrorsNameTheFlag) {
  test::TempDir dir;
  const auto error_of = [](const std::vector<std::string>& args) {
    const test::CommandResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    return r.err;
  };
  const std::vector<std::string> build = {"map", "build", "--model", "synthetic:office-floor", "--sequence",
                                          (dir / "none").string(), "--out", (dir / "m.sqlite").string()};
  const auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = build;
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  EXPECT_NE(error_of(with({"--top-k", "0"})).find("--top-k must be at least 1, not 0"), std::string::npos);
  EXPECT_NE(error_of(with({"--top-k", "two"})).find("--top-k expects an integer, got 'two'"), std::string::npos);
  EXPECT_NE(error_of(with({"--theta", "inf"})).find("--theta expects a number, got 'inf'"), std::string::npos);
  EXPECT_NE(error_of(with({"--threads", "-2"})).find("--threads must be 0 (all cores) or more, not -2"), std::string::npos);
  EXPECT_NE(error_of(with({"--layout", "onnx"})).find("--layout: 'onnx' is not a weight layout (auto, hf or open_clip)"),
            std::string::npos);
  EXPECT_NE(error_of(with({"--llm-samples", "0"})).find("--llm-samples must be at least 1, not 0"), std::string::npos);
}

TEST(CliOptions, DocsCliMdIsCurrent) {
  const test::CommandResult r = run_cli({"help", "--markdown"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::filesystem::path docs = test::repo_data_dir().parent_path() / "docs" / "cli.md";
  std::ifstream in(docs);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, r.out) << docs << " is stale: run build/fmloc help --markdown > docs/cli.md";
}

TEST(CliOptions, OneCommandTableDrivesHelpAndDispatch) {
  const test::CommandResult usage = run_cli({"--help"});
  ASSERT_EQ(usage.exit_code, 0);
  for (const char* command : {"demo", "map", "localize", "eval", "align", "report", "landmarks", "labels", "models",
                              "embed", "tokenize", "bench", "help"})
    EXPECT_NE(usage.out.find(fmt::format("\n  {} ", command)), std::string::npos) << command;
  EXPECT_FALSE(help_of({"map", "build"}).empty());
  EXPECT_EQ(run_cli({"help", "map", "build"}).out, help_of({"map", "build"}));
  EXPECT_NE(help_of({"help"}).find("fmloc help --markdown"), std::string::npos);
  const test::CommandResult unknown = run_cli({"map", "rebuild"});
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.err.find("unknown subcommand 'rebuild' (build, merge, index, info, export or add-labels)"), std::string::npos)
      << unknown.err;
  EXPECT_EQ(run_cli({"frobnicate"}).exit_code, 2);
}

}  // namespace
}  // namespace fmloc
