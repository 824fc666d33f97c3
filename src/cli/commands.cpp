// The command table of fmloc, and what is made from it: dispatch, the usage lines and docs/cli.md.
#include "cli/commands.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

#include "fmloc/core.hpp"

namespace fmloc::cli {

std::string help_help();
int run_help(const std::vector<std::string>& args);

namespace {

constexpr Command kMapCommands[] = {
    {"build", "describe a reference sequence into a map file (resumable)", run_map_build, map_build_help},
    {"merge", "join the parts of a sharded map build (map build --shard) into one map", run_map_merge,
     map_merge_help},
    {"index", "store a global index of a map's image embeddings, for large maps", run_map_index, map_index_help},
    {"info", "summarize a map", run_map_info, map_info_help},
    {"export", "write every descriptor as sorted CSV", run_map_export, map_export_help},
    {"add-labels", "add object labels to a map, encoding only the new label texts", run_map_add_labels,
     map_add_labels_help},
};
constexpr Command kLandmarksCommands[] = {
    {"learn", "learn which labels matter (leave-one-label-out or greedy), write a landmark list", run_landmarks_learn,
     landmarks_learn_help},
};
constexpr Command kLabelsCommands[] = {
    {"suggest", "candidate object labels per room type from a language model", run_labels_suggest,
     labels_suggest_help},
};
constexpr Command kModelsCommands[] = {
    {"pull", "download a CLIP model from the Hugging Face hub", run_models_pull, models_pull_help},
};
constexpr Command kPatchNetVladCommands[] = {
    {"extract", "Patch-NetVLAD features of images, the files feature_extract.py writes", run_patchnetvlad_extract,
     patchnetvlad_extract_help},
    {"match", "rerank NetVLAD candidates with Patch-NetVLAD features, as feature_match.py does",
     run_patchnetvlad_match, patchnetvlad_match_help},
};
constexpr Command kBenchCommands[] = {
    {"clip", "the CLIP engine on a model with random weights", run_bench_clip, bench_clip_help},
    {"localize", "per-frame latency of localize against a map of random references", run_bench_localize,
     bench_localize_help},
};

constexpr Command kCommands[] = {
    {"demo", "map, localize, evaluate and learn landmarks on the synthetic office floor", run_demo, demo_help},
    {"map", "build a map from a reference sequence (build, merge), inspect it (info, export), add labels", nullptr, nullptr,
     kMapCommands},
    {"localize", "match a query sequence against a map, write RESULTS.csv", run_localize, localize_help},
    {"search", "rank a map's frames or rooms for a text: where is the coffee machine?", run_search, search_help},
    {"eval", "the paper's table: mean error and room detection per room, Recall@N", run_eval, eval_help},
    {"align", "move a query recording's poses into the reference recording's frame (image pairs)", run_align,
     align_help},
    {"patchnetvlad", "the NetVLAD and Patch-NetVLAD baselines as the official scripts run them (extract, match)",
     nullptr, nullptr, kPatchNetVladCommands},
    {"report", "an HTML page of a results file: the table, a trajectory plot, query/match thumbnails", run_report,
     report_help},
    {"serve", "an HTTP service robots stream frames to, with a live page of where they are", run_serve, serve_help},
    {"landmarks", "learn which labels matter (leave-one-label-out or greedy), write a landmark list", nullptr, nullptr,
     kLandmarksCommands},
    {"labels", "suggest candidate object labels per room type from a language model", nullptr, nullptr,
     kLabelsCommands},
    {"models", "download a CLIP model from the Hugging Face hub (models pull REPO_ID)", nullptr, nullptr,
     kModelsCommands},
    {"embed", "encode images and texts with a CLIP model, write a .safetensors file", run_embed, embed_help},
    {"tokenize", "print CLIP token ids of each text, one JSON array per line", run_tokenize, tokenize_help},
    {"bench", "benchmark the CLIP engine (bench clip) or localize (bench localize)", nullptr, nullptr,
     kBenchCommands},
    {"help", "print a command's help, or every command's as Markdown (docs/cli.md)", run_help, help_help},
};

std::string names(std::span<const Command> table, std::string_view last_separator) {
  std::string out;
  for (std::size_t i = 0; i < table.size(); ++i)
    out += fmt::format("{}{}", i == 0 ? "" : i + 1 == table.size() ? last_separator : ", ", table[i].name);
  return out;
}

std::string listing(std::span<const Command> table) {
  std::size_t width = 0;
  for (const Command& c : table) width = std::max(width, c.name.size());
  std::string out;
  for (const Command& c : table) out += fmt::format("  {:<{}}  {}\n", c.name, width, c.summary);
  return out;
}

bool asks_help(const std::string& arg) { return arg == "--help" || arg == "-h"; }

}  // namespace

std::string help_help() {
  return "usage: fmloc help [COMMAND [SUBCOMMAND]]\n       fmloc help --markdown\n\n"
         "Prints fmloc --help, or the help of a command; --markdown prints every command's help as\n"
         "Markdown, the text of docs/cli.md.\n";
}

int run_help(const std::vector<std::string>& args) {
  if (std::ranges::any_of(args, asks_help)) {
    std::fputs(help_help().c_str(), stdout);
    return 0;
  }
  if (args.size() == 1 && args[0] == "--markdown") {
    std::fputs(cli_markdown().c_str(), stdout);
    return 0;
  }
  std::span<const Command> table = commands();
  const Command* command = nullptr;
  for (const std::string& name : args) {
    const auto found = std::ranges::find(table, name, &Command::name);
    if (found == table.end()) throw Error(fmt::format("no command '{}' (see fmloc --help)", name));
    command = &*found;
    table = command->subcommands;
  }
  const std::string text = !command ? usage() : command->run ? command->help() : subcommands_usage(*command);
  std::fputs(text.c_str(), stdout);
  return 0;
}

std::span<const Command> commands() { return kCommands; }

std::string usage() {
  return "usage: fmloc <command> [options]\n\ncommands:\n" + listing(kCommands) +
         "\nRun fmloc <command> --help for the options of a command; fmloc --version prints the version.\n";
}

std::string subcommands_usage(const Command& command) {
  std::string alternatives;
  for (const Command& s : command.subcommands) alternatives += fmt::format("{}{}", alternatives.empty() ? "" : "|", s.name);
  return fmt::format("usage: fmloc {} <{}> ...\n\n{}\nRun fmloc {} <subcommand> --help for its options.\n", command.name,
                     alternatives, listing(command.subcommands), command.name);
}

int run_command(std::span<const Command> table, const std::vector<std::string>& args) {
  const auto command = std::ranges::find(table, args.front(), &Command::name);
  if (command == table.end()) {

    throw Error(fmt::format("unknown subcommand '{}' ({})", args.front(), names(table, " or ")));
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (command->run) return command->run(rest);
  if (rest.empty() || asks_help(rest.front())) {
    std::fputs(subcommands_usage(*command).c_str(), rest.empty() ? stderr : stdout);
    return rest.empty() ? 2 : 0;
  }
  return run_command(command->subcommands, rest);
}

std::string cli_markdown() {
  std::string out =
      "# fmloc command line\n\n"
      "Generated by `fmloc help --markdown` from the command table and the options tables\n"
      "(`include/fmloc/options.hpp`); a test fails when this file is stale. Every flag is also a key of a\n"
      "`--config` TOML file where the command takes one.\n\n```\n" +
      usage() + "```\n";
  const auto section = [&](const std::string& title, const std::string& help) {
    out += fmt::format("\n## fmloc {}\n\n```\n{}```\n", title, help);
  };
  for (const Command& c : kCommands) {
    if (c.name == "help") continue;
    if (c.run) {
      section(std::string(c.name), c.help());
      continue;
    }
    for (const Command& s : c.subcommands) section(fmt::format("{} {}", c.name, s.name), s.help());
  }
  return out;
}

}  // namespace fmloc::cli
