#include "cli/command_options.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "cli/progress.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::cli {

bool selects(const Fields& fields, const std::string& field) {
  if (fields.empty()) return true;
  return std::ranges::any_of(fields, [&](const std::string& f) {
    return f == field || (f.ends_with('.') && field.starts_with(f));
  });
}

void Flags::add(OptionSpec spec, FlagHelp help) {
  if (std::ranges::find(specs_, spec.name, &OptionSpec::name) != specs_.end()) return;  // shared by two groups
  specs_.push_back(std::move(spec));
  help_.push_back(std::move(help));
}

Flags& Flags::own(std::string flag, std::string value, std::string help, std::string default_words) {
  const bool takes_value = !value.empty();
  add({flag, takes_value}, {flag, std::move(value), std::move(help), default_words.empty() ? "" : ": " + default_words});
  return *this;
}

Flags& Flags::help_of(const std::string& flag, std::string help) {
  for (FlagHelp& h : help_)
    if (h.flag == flag) h.help = std::move(help);
  return *this;
}

std::vector<OptionSpec> Flags::specs() const {
  std::vector<OptionSpec> specs = specs_;
  specs.push_back({"help", false});
  return specs;
}

std::string Flags::help() const {
  // "  --flag VALUE" and the help from column 22, as the commands' own lines; continuation lines
  // too, and the default on a line of its own where the last would grow too long.
  constexpr std::size_t kColumn = 21, kWidth = 100;
  const std::string indent(kColumn, ' ');
  std::string out;
  for (const FlagHelp& h : help_) {
    std::string line = "  --" + h.flag + (h.value.empty() ? "" : " " + h.value);
    line += line.size() + 2 <= kColumn ? std::string(kColumn - line.size(), ' ') : "  ";
    for (std::size_t start = 0;;) {
      const std::size_t end = h.help.find('\n', start);
      line += h.help.substr(start, end - start);
      if (end == std::string::npos) break;
      out += line + "\n";
      line = indent;
      start = end + 1;
    }
    if (!h.default_text.empty()) {
      const std::string text = "(default" + h.default_text + ")";
      line += line.size() + 1 + text.size() <= kWidth ? " " + text : "\n" + indent + text;
    }
    out += line + "\n";
  }
  return out;
}

namespace {

OptionValue parsed(const std::string& flag, const std::string& text, OptionType type, const std::string& unset_word) {
  if (!unset_word.empty() && text == unset_word) return std::monostate{};
  const std::string alternative = unset_word.empty() ? "" : " or " + unset_word;
  if (type == OptionType::Integer) {
    std::int64_t n = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), n);
    if (ec != std::errc() || end != text.data() + text.size())
      throw Error("--" + flag + " expects an integer" + alternative + ", got '" + text + "'");
    return n;
  }
  if (type == OptionType::Number) {
    double x = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
    if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(x))
      throw Error("--" + flag + " expects a number" + alternative + ", got '" + text + "'");
    return x;
  }
  return text;
}

}  // namespace

OptionValue flag_value(const Args& args, const OptionInfo& row) {
  const std::string& flag = row.flag;
  const char separator = row.separator;
  if (row.type == OptionType::Flag) return !row.negated;
  if (row.type != OptionType::Texts) return parsed(flag, *args.last(flag), row.type, row.unset_word);
  std::vector<std::string> values;
  for (const std::string& value : args.all(flag)) {
    if (!separator) {
      values.push_back(value);
      continue;
    }
    for (std::size_t start = 0; start <= value.size();) {
      const std::size_t end = std::min(value.find(separator, start), value.size());
      values.push_back(value.substr(start, end - start));
      start = end + 1;
    }
  }
  return values;
}

std::string with_flag_names(std::string message) {
  static const std::vector<std::pair<std::string, std::string>> names = option_flag_names();
  for (const auto& [name, flag] : names)
    for (std::size_t at = message.find(name); at != std::string::npos; at = message.find(name, at + flag.size()))
      message.replace(at, name.size(), flag);
  return message;
}

// ---- The shared groups -------------------------------------------------------------------------

const char* const kModelOrSyntheticHelp =
    "CLIP model folder (Hugging Face or OpenCLIP layout) or a pulled hub repository id, or\n"
    "synthetic:office-floor for the simulated sensor of the synthetic world (see fmloc demo)";
const char* const kMapsModelHelp = "where the map's model is now, if it moved (the same model)";

Flags& engine_flags(Flags& flags, const std::string& model_help, bool reads_map) {
  flags.own("model", "DIR", model_help).rows<ClipOptions>();
  if (reads_map) flags.rows<LocalizerOptions>({"allow_precision_mismatch"});
  return flags;
}

Flags& descriptor_flags(Flags& flags) {
  return flags.rows<MapBuildOptions>({"labels"})
      .own("extra-labels", "FILE", "labels added to the list; repeatable")
      .rows<MapBuildOptions>({"prompt", "top_k", "room_labels", "room_prompt", "room_candidates", "theta", "llm.",
                              "embeddings.", "server_deadline_s"})
      .help_of("llm-url",
               "propose rooms with a language model on this OpenAI-compatible server\n"
               "(llama-server, Ollama, vLLM, OpenAI: http://127.0.0.1:8080, /v1 optional);\n"
               "the API key comes from FMLOC_LLM_API_KEY (else OPENAI_API_KEY); answers are\n"
               "cached in the map; the built-in proposer answers where the model names no room")
      .own("config", "FILE",
           "a TOML file of these options, keys named like the long flags\n"
           "(llm-url = \"http://...\"); the command line wins");
}

Flags& ranking_flags(Flags& flags) {
  return flags
      .rows<LocalizerOptions>({"top_n", "min_score", "top_k", "theta", "landmarks", "landmark_rule", "landmark_empty",
                               "mode"})
      .rows<CompareOptions>({"online"})
      .rows<LocalizerOptions>({"local_candidates", "local_source", "local_scores.", "patchnetvlad_candidates", "netvlad",
                               "index.kind", "index.exact_below", "index.nprobe"});
}

Flags& server_flags(Flags& flags) {
  return flags.rows<LocalizerOptions>({"llm_url", "embedding_url", "server_deadline_s", "answer_cache"})
      .own("config", "FILE", "a TOML file of these options, keys named like the long flags");
}

// ---- The option structs from the command line --------------------------------------------------

ClipOptions engine_options(const Args& args) {
  ClipOptions options;
  apply(args, options);
  return options;
}

MapBuildOptions map_build_options(const Args& args) {
  MapBuildOptions o;
  apply(args, o, {"model", "prompt", "top_k", "room_prompt", "room_candidates", "theta", "llm.", "embeddings.",
                  "server_deadline_s", "rebuild", "local_features", "skip_unmatched_tum_frames", "shard", "netvlad",
                  "patchnetvlad_config", "engine."});
  o.model = args.required("model");
  o.labels = args.last("labels") ? read_label_file(*args.last("labels")) : default_object_labels();
  for (const std::string& file : args.all("extra-labels")) o.labels = extend_labels(std::move(o.labels), read_label_file(file), file);
  if (const auto file = args.last("room-labels")) o.room_labels = read_label_file(*file);
  o.on_progress = progress_lines("map build");
  return o;
}

LocalizerOptions localizer_options(const Args& args, const std::string& command, const Sequence* queries) {
  LocalizerOptions o;
  apply(args, o, {"top_n", "min_score", "top_k", "theta", "landmark_empty", "mode", "local_candidates",
                  "local_source", "local_scores.", "patchnetvlad_candidates", "netvlad", "model", "llm_url", "embedding_url", "server_deadline_s", "answer_cache",
                  "allow_precision_mismatch", "engine."});
  // A landmark file carries the rule it was learned with, which --landmark-rule may only repeat.
  apply(args, o, {"landmark_rule"});
  if (const auto file = args.last("landmarks")) {
    const LandmarkFile landmarks = read_landmark_file(*file);
    if (args.last("landmark-rule") && o.landmark_rule != landmarks.rule)
      throw Error(fmt::format("--landmark-rule {} differs from the rule {} was learned with ({})",
                              landmark_rule_name(o.landmark_rule), *file, landmark_rule_name(landmarks.rule)));
    o.landmarks = landmarks.landmarks;
    o.landmark_rule = landmarks.rule;
  }
  if (!o.local_scores.file.empty() && queries)
    for (const Frame& f : queries->frames) o.local_scores.query_names.push_back(f.name);
  if (!args.last("answer-cache")) o.answer_cache = user_answer_cache();
  o.on_progress = progress_lines(command);
  return o;
}

std::vector<std::size_t> filter_order(const Sequence& sequence) {
  try {
    return time_order(sequence);
  } catch (const Error& e) {
    throw Error(std::string("--filter: ") + e.what());
  }
}

Sequence read_sequence_as_asked(const Args& args, const std::string& dir, SequenceOptions options) {
  apply(args, options, {"skip_unmatched_tum_frames"});
  return read_sequence(dir, options);
}

Sequence read_queries(const Args& args, const Map& map, const std::string& dir, bool require_poses) {
  // Localizing needs no poses: without --skip-unposed a frame without one is localized all the same.
  SequenceOptions options{.require_poses = require_poses, .keep_unmatched_tum_frames = !require_poses};
  apply(args, options, {"skip_unmatched_tum_frames"});
  return fmloc::read_queries(map, dir, options);
}

std::string positional_map(const Args& args, const std::string& usage) {
  if (args.positionals().empty()) throw Error("the map file is missing: " + usage);
  return args.positionals().front();
}

bool print_help_if_asked(const Args& args, const std::string& help) {
  if (!args.flag("help")) return false;
  std::fputs(help.c_str(), stdout);
  return true;
}

}  // namespace fmloc::cli
