#pragma once
// The fmloc commands: one table (commands.cpp) drives dispatch, fmloc --help, each command's help
// and docs/cli.md. Each command's run takes the arguments after its name and returns the exit
// status; errors are thrown as fmloc::Error and printed by main.
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc::cli {

struct Command {
  std::string_view name;
  std::string_view summary;  // one line of fmloc --help
  int (*run)(const std::vector<std::string>& args) = nullptr;  // null: a command of subcommands
  std::string (*help)() = nullptr;
  std::span<const Command> subcommands = {};
};

// Every command, in fmloc --help's order.
std::span<const Command> commands();
// Runs the command (or subcommand) args[0] names with the arguments after it.
int run_command(std::span<const Command> table, const std::vector<std::string>& args);
// fmloc --help, and the help of a command of subcommands.
std::string usage();
std::string subcommands_usage(const Command& command);
// docs/cli.md: every command's and subcommand's help, as `fmloc help --markdown` prints it.
std::string cli_markdown();

int run_demo(const std::vector<std::string>& args);
std::string demo_help();
int run_map_build(const std::vector<std::string>& args);
std::string map_build_help();
int run_map_info(const std::vector<std::string>& args);
std::string map_info_help();
int run_map_export(const std::vector<std::string>& args);
std::string map_export_help();
int run_map_merge(const std::vector<std::string>& args);
std::string map_merge_help();
int run_map_index(const std::vector<std::string>& args);
std::string map_index_help();
int run_map_add_labels(const std::vector<std::string>& args);
std::string map_add_labels_help();
int run_localize(const std::vector<std::string>& args);
std::string localize_help();
int run_search(const std::vector<std::string>& args);
std::string search_help();
int run_eval(const std::vector<std::string>& args);
std::string eval_help();
int run_align(const std::vector<std::string>& args);
std::string align_help();
int run_patchnetvlad_extract(const std::vector<std::string>& args);
std::string patchnetvlad_extract_help();
int run_patchnetvlad_match(const std::vector<std::string>& args);
std::string patchnetvlad_match_help();
int run_serve(const std::vector<std::string>& args);
std::string serve_help();
int run_report(const std::vector<std::string>& args);
std::string report_help();
int run_landmarks_learn(const std::vector<std::string>& args);
std::string landmarks_learn_help();
int run_labels_suggest(const std::vector<std::string>& args);
std::string labels_suggest_help();
int run_models_pull(const std::vector<std::string>& args);
std::string models_pull_help();
int run_embed(const std::vector<std::string>& args);
std::string embed_help();
int run_tokenize(const std::vector<std::string>& args);
std::string tokenize_help();
int run_bench_clip(const std::vector<std::string>& args);
std::string bench_clip_help();
int run_bench_localize(const std::vector<std::string>& args);
std::string bench_localize_help();

}  // namespace fmloc::cli
