#pragma once
// The options the fmloc commands share, parsed into the API's option structs, and their help text,
// whose defaults are those structs' default values.
#include <filesystem>
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "fmloc/fmloc.hpp"

namespace fmloc::cli {

// A flag's value parsed by `parse`, its error prefixed with the flag ("--mode: ...").
template <typename Parse>
auto parse_flag(const char* flag, const std::string& value, Parse parse) {
  try {
    return parse(value);
  } catch (const Error& e) {
    throw Error(std::string(flag) + ": " + e.what());
  }
}

// The per-user answer cache of the command line: $XDG_CACHE_HOME/fmloc/answers.sqlite, else
// ~/.cache/fmloc/answers.sqlite; in memory when neither is set.
std::filesystem::path user_answer_cache();

// --model and how the model is run: --layout, --threads, --batch-size, --max-pixels, --precision
// (and --help); commands that encode for an existing map (reads_map) take --allow-precision-mismatch.
std::vector<OptionSpec> with_engine_options(std::vector<OptionSpec> options, bool reads_map = false);
std::string engine_help(const std::string& model_line, bool reads_map = false);
ClipOptions engine_options(const Args& args);
Precision precision_option(const Args& args);  // --precision, default fp32
// The --model line of commands that take the synthetic world's model too.
extern const char* const kModelOrSyntheticHelp;

// What map build records: labels, prompts, the room proposer, θ, the servers (--llm-*, --embed-*,
// --config).
std::vector<OptionSpec> with_descriptor_options(std::vector<OptionSpec> options);
std::string descriptor_help();
MapBuildOptions map_build_options(const Args& args);

// --top-k and --theta: how descriptors are compared.
std::vector<OptionSpec> with_match_options(std::vector<OptionSpec> options);
std::string match_help();
// --landmark-rule and --landmark-empty: how landmarks filter descriptors.
std::vector<OptionSpec> with_landmark_filter_options(std::vector<OptionSpec> options);
std::string landmark_filter_help();
// Those and --top-n, --min-score, --landmarks, --mode, --online, --local-candidates, --local-scores and
// --local-scores-are-distances: how queries are ranked.
std::vector<OptionSpec> with_ranking_options(std::vector<OptionSpec> options);
std::string ranking_help();
// --filter and --filter-motion: sequence filtering along the query path; with_temperature:
// --filter-temperature too (one trajectory in one mode).
std::vector<OptionSpec> with_filter_options(std::vector<OptionSpec> options, bool with_temperature = false);
std::string filter_help(bool with_temperature = false);
// The last --filter, --filter-motion and --filter-temperature; "--filter: ..." for a name that is
// not a filter.
TrajectoryOptions trajectory_options(const Args& args);
// Every --filter, in order.
std::vector<SequenceFilter> sequence_filters(const Args& args);
// The frames' order for filtering (time_order), naming --filter in the error for a sequence
// without one.
std::vector<std::size_t> filter_order(const Sequence& sequence);

// --llm-url, --embed-url (where a map's servers are now), --answer-cache and --config.
std::vector<OptionSpec> with_server_options(std::vector<OptionSpec> options);
std::string server_help();

// The localizer options of whichever of those groups the command has. queries: the sequence to be
// localized, whose names are the rows of a --local-scores .npy file.
LocalizerOptions localizer_options(const Args& args, const std::string& command, const Sequence* queries = nullptr);

// The sequence of a map's queries: image files required where the map's model reads them.
Sequence read_queries(const Map& map, const std::string& dir, bool require_poses);

// The map file named by the first positional argument.
std::string positional_map(const Args& args, const std::string& usage);

// A command with one subcommand (landmarks learn, labels suggest): runs `run` on the arguments after
// its name, prints `help` for --help or -h alone, and throws for anything else.
int run_subcommand(const std::vector<std::string>& args, const std::string& command, const std::string& subcommand,
                   const std::string& help, int (*run)(const std::vector<std::string>&));

// Prints help and returns true when --help was given.
bool print_help_if_asked(const Args& args, const std::string& help);

}  // namespace fmloc::cli
