#pragma once
// Each option of the API's option structs is defined once: as a row of its struct's table, beside
// the field's initializer, which is its only default. A row names the field, the command line's
// flag, the Python keyword, the value in help, the help text and the check. The command line's
// parser, its --help and error names, the TOML keys of --config, the Python keywords and
// docs/cli.md are all made from these tables.
//
//   for (const auto& row : fmloc::option_table<fmloc::LocalizerOptions>().rows)
//     std::printf("--%s  %s (default %s)\n", row.flag.c_str(), row.help.c_str(),
//                 fmloc::show_option(row.get(fmloc::LocalizerOptions{})).c_str());
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "fmloc/export.hpp"

namespace fmloc {

struct AddLabelsOptions;
struct AlignOptions;
struct ClipOptions;
struct CompareOptions;
struct EmbeddingServerOptions;
struct EvalOptions;
struct GlobalIndexOptions;
struct LabelSuggestOptions;
struct LandmarkOptions;
struct LlmOptions;
struct LocalizerOptions;
struct MapBuildOptions;
struct MapMergeOptions;
struct PatchNetVladExtractOptions;
struct PatchNetVladMatchOptions;
struct PullOptions;
struct ReportOptions;
struct SearchOptions;
struct SequenceOptions;
struct ServeOptions;
struct TrajectoryOptions;

// A value as a command line, a TOML file or Python gives it. std::monostate is "unset": an empty
// std::optional field.
using OptionValue = std::variant<std::monostate, bool, std::int64_t, double, std::string, std::vector<std::string>>;

enum class OptionType {
  Flag,     // bool: a flag without a value on the command line
  Integer,  // int or std::uint64_t
  Number,   // double
  Text,     // std::string or std::filesystem::path
  Choice,   // an enum, by name (OptionRow::choices)
  Texts,    // std::vector<std::string>, or of an enum or int: a repeatable flag
};

// What a row says of its field, whatever struct it is in.
struct FMLOC_API OptionInfo {
  std::string field;    // the field's path in the struct: "top_k", "engine.threads", "llm.url"
  std::string flag;     // the long flag without its dashes, "top-k"; empty: not on the command line
  std::string keyword;  // the Python keyword, "top_k"; empty: not a keyword
  std::string value;    // the value's name in --help: "N"
  std::string help;     // what it does; lines after the first are continuations
  // What the default is, in words, where the value alone does not say it ("all cores", "the
  // map's"); empty: the default value itself, or none for a flag or an unset optional.
  std::string default_help;
  // An optional field's word for unset on the command line and in --config ("auto"), shown as its
  // default; empty: the command line cannot unset it.
  std::string unset_word;
  OptionType type = OptionType::Text;
  bool optional = false;              // a std::optional field, unset by default
  bool negated = false;               // the flag sets the bool field to false (--no-local-features)
  char separator = 0;                 // Texts: one value on the command line, split at this
  std::vector<std::string> choices;   // Choice: the names
  // Why a value is out of range ("must be at least 1, not 0"), empty when it is in range; checked
  // by check_options and by the struct's check().
  std::function<std::string(const OptionValue&)> check;
};

template <class Options>
struct OptionRow : OptionInfo {
  std::function<OptionValue(const Options&)> get;
  // Throws fmloc::Error "must be ..." for a value of the wrong type or range, the enum's parse
  // error for a name that is not a choice.
  std::function<void(Options&, const OptionValue&)> set;
};

template <class Options>
struct OptionTable {
  std::string name;  // "LocalizerOptions": errors name an option as name::field
  std::vector<OptionRow<Options>> rows;
  const OptionRow<Options>* find_flag(std::string_view flag) const {
    for (const auto& row : rows)
      if (row.flag == flag) return &row;
    return nullptr;
  }
};

// The table of each options struct named above.
template <class Options>
const OptionTable<Options>& option_table();
template <> FMLOC_API const OptionTable<AddLabelsOptions>& option_table();
template <> FMLOC_API const OptionTable<AlignOptions>& option_table();
template <> FMLOC_API const OptionTable<ClipOptions>& option_table();
template <> FMLOC_API const OptionTable<CompareOptions>& option_table();
template <> FMLOC_API const OptionTable<EmbeddingServerOptions>& option_table();
template <> FMLOC_API const OptionTable<EvalOptions>& option_table();
template <> FMLOC_API const OptionTable<GlobalIndexOptions>& option_table();
template <> FMLOC_API const OptionTable<LabelSuggestOptions>& option_table();
template <> FMLOC_API const OptionTable<LandmarkOptions>& option_table();
template <> FMLOC_API const OptionTable<LlmOptions>& option_table();
template <> FMLOC_API const OptionTable<LocalizerOptions>& option_table();
template <> FMLOC_API const OptionTable<MapBuildOptions>& option_table();
template <> FMLOC_API const OptionTable<MapMergeOptions>& option_table();
template <> FMLOC_API const OptionTable<PatchNetVladExtractOptions>& option_table();
template <> FMLOC_API const OptionTable<PatchNetVladMatchOptions>& option_table();
template <> FMLOC_API const OptionTable<PullOptions>& option_table();
template <> FMLOC_API const OptionTable<ReportOptions>& option_table();
template <> FMLOC_API const OptionTable<SearchOptions>& option_table();
template <> FMLOC_API const OptionTable<SequenceOptions>& option_table();
template <> FMLOC_API const OptionTable<ServeOptions>& option_table();
template <> FMLOC_API const OptionTable<TrajectoryOptions>& option_table();

[[noreturn]] FMLOC_API void throw_option_error(std::string_view table, std::string_view field, std::string_view why);

// Throws fmloc::Error "Struct::field must ..." for the first row whose value is out of range.
template <class Options>
void check_options(const Options& options) {
  const OptionTable<Options>& table = option_table<Options>();
  for (const auto& row : table.rows)
    if (row.check) {
      const std::string why = row.check(row.get(options));
      if (!why.empty()) throw_option_error(table.name, row.field, why);
    }
}

// A value as --help and docs/cli.md print it: 5, 0.75, "text", a,b; "" for unset or an empty text.
FMLOC_API std::string show_option(const OptionValue& value);

// Every option name the library's errors use ("LocalizerOptions::top_k", "MapBuildOptions::engine.threads")
// with its command-line flag ("--top-k", "--threads"), longest name first.
FMLOC_API std::vector<std::pair<std::string, std::string>> option_flag_names();

}  // namespace fmloc
