#pragma once
// The flags of the fmloc commands. Most are rows of the API's option tables (fmloc/options.hpp):
// their names, help and defaults come from there, and apply() sets the struct's fields from the
// command line. The others are the command's own (its files and folders), declared with own().
#include <filesystem>
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/options.hpp"

namespace fmloc::cli {

// Which rows of a table a command takes: fields by name, or every field under a prefix ending in
// '.' ("engine."); empty: every row with a flag.
using Fields = std::vector<std::string>;
bool selects(const Fields& fields, const std::string& field);

// One flag in --help and in docs/cli.md.
struct FlagHelp {
  std::string flag, value, help;
  std::string default_text;  // " 5", or words: ": the map's"; "" for none
};

// The flags of one command, in the order of its --help.
class Flags {
 public:
  // The rows of Options' table in `fields` that have a flag, their defaults from `defaults`.
  template <class Options>
  Flags& rows(const Fields& fields = {}, const Options& defaults = {}) {
    for (const auto& row : option_table<Options>().rows)
      if (!row.flag.empty() && selects(fields, row.field))
        add({row.flag, row.type != OptionType::Flag},
            {row.flag, row.type == OptionType::Flag ? "" : row.value, row.help, default_text(row, defaults)});
    return *this;
  }
  // A flag of the command's own; value "" for a flag without one, default_words "" for no default.
  Flags& own(std::string flag, std::string value, std::string help, std::string default_words = "");
  // Replaces the help of a flag already added (the command's own wording of a shared row).
  Flags& help_of(const std::string& flag, std::string help);

  // What Args parses: these flags and --help.
  std::vector<OptionSpec> specs() const;
  // The "options:" lines of --help.
  std::string help() const;

 private:
  template <class Options>
  static std::string default_text(const OptionRow<Options>& row, const Options& defaults) {
    if (!row.default_help.empty()) return ": " + row.default_help;
    if (row.type == OptionType::Flag) return "";
    const std::string text = show_option(row.get(defaults));
    if (text.empty()) return row.unset_word.empty() ? "" : " " + row.unset_word;
    return row.value == "TEXT" ? " \"" + text + "\"" : " " + text;
  }
  void add(OptionSpec spec, FlagHelp help);

  std::vector<OptionSpec> specs_;
  std::vector<FlagHelp> help_;
};

// The value of a row as the command line gives it (unset for its unset word), "--flag expects ..."
// when it does not parse.
OptionValue flag_value(const Args& args, const OptionInfo& row);

// Sets every field of `fields` whose flag the command line gives; "--flag: why" for a value the
// field refuses.
template <class Options>
void apply(const Args& args, Options& options, const Fields& fields = {}) {
  for (const auto& row : option_table<Options>().rows) {
    if (row.flag.empty() || !selects(fields, row.field)) continue;
    if (row.type == OptionType::Flag ? !args.flag(row.flag) : args.all(row.flag).empty()) continue;
    const OptionValue value = flag_value(args, row);
    try {
      row.set(options, value);
    } catch (const Error& e) {
      const std::string why = e.what();
      throw Error("--" + row.flag + (why.starts_with("must ") ? " " : ": ") + why);
    }
  }
}

// The message with every API option name (LocalizerOptions::top_k) replaced by its flag (--top-k).
std::string with_flag_names(std::string message);

// The flag groups the commands share.
// --model (with the command's own help) and how the model runs; reads_map: --allow-precision-mismatch.
Flags& engine_flags(Flags& flags, const std::string& model_help, bool reads_map = false);
extern const char* const kModelOrSyntheticHelp;
extern const char* const kMapsModelHelp;
// What map build records: labels, prompts, the room proposer, θ, the servers and --config.
Flags& descriptor_flags(Flags& flags);
// How queries are ranked: --top-n, --min-score, --top-k, --theta, --landmarks, the landmark rule,
// --mode, --online, the local candidates and scores.
Flags& ranking_flags(Flags& flags);
// The servers a map names, the answer cache and --config.
Flags& server_flags(Flags& flags);

ClipOptions engine_options(const Args& args);
MapBuildOptions map_build_options(const Args& args);
// The localizer options of whichever of those groups the command has. queries: the sequence to be
// localized, whose names are the rows of a --local-scores .npy file.
LocalizerOptions localizer_options(const Args& args, const std::string& command, const Sequence* queries = nullptr);
// The frames' order for filtering (time_order), naming --filter in the error for a sequence
// without one.
std::vector<std::size_t> filter_order(const Sequence& sequence);

// The sequence in the folder, with --skip-unposed (SequenceOptions' rows) applied to the options.
Sequence read_sequence_as_asked(const Args& args, const std::string& dir, SequenceOptions options);
// The sequence of a map's queries: image files required where the map's model reads them; where
// poses are not required, TUM frames without one are kept (unless --skip-unposed).
Sequence read_queries(const Args& args, const Map& map, const std::string& dir, bool require_poses);

// The map file named by the first positional argument.
std::string positional_map(const Args& args, const std::string& usage);

// Prints help and returns true when --help was given.
bool print_help_if_asked(const Args& args, const std::string& help);

}  // namespace fmloc::cli
