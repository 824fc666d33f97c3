#include "cli/command_options.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>

#include "cli/progress.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::cli {
namespace {

// "--name" followed by the help text, the text starting in column 22 as the other lines do.
std::string option_line(const std::string& flag, const std::string& text) {
  std::string line = "  " + flag;
  line += line.size() < 21 ? std::string(21 - line.size(), ' ') : "  ";
  return line + text + "\n";
}

std::string fixed(double value) { return fmt::format("{}", value); }

std::vector<std::string> read_object_labels(const Args& args) {
  std::vector<std::string> labels = args.last("labels") ? read_label_file(*args.last("labels")) : default_object_labels();
  for (const std::string& file : args.all("extra-labels")) labels = extend_labels(std::move(labels), read_label_file(file), file);
  return labels;
}

}  // namespace

std::filesystem::path user_answer_cache() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return std::filesystem::path(xdg) / "fmloc" / "answers.sqlite";
  if (const char* home = std::getenv("HOME"); home && *home)
    return std::filesystem::path(home) / ".cache" / "fmloc" / "answers.sqlite";
  return {};
}

const char* const kModelOrSyntheticHelp =
    "CLIP model folder (Hugging Face or OpenCLIP layout) or a pulled hub repository id, or\n"
    "                     synthetic:office-floor for the simulated sensor of the synthetic world (see fmloc demo)";

std::vector<OptionSpec> with_engine_options(std::vector<OptionSpec> options, bool reads_map) {
  for (const char* name : {"model", "layout", "threads", "batch-size", "max-pixels", "precision"})
    options.push_back({name, true});
  if (reads_map) options.push_back({"allow-precision-mismatch", false});
  options.push_back({"help", false});
  return options;
}

std::string engine_help(const std::string& model_line, bool reads_map) {
  const ClipOptions defaults;
  const std::string precision =
      option_line("--precision P",
                  "fp32 (default) or bf16: bf16 stores the dense layers' weights in bfloat16 and runs\n"
                  "                     their products in bf16 (needs a CPU with avx512_bf16 or AMX)") +
      (reads_map ? option_line("--allow-precision-mismatch", "\n                     encode at another --precision than the map was built at")
                 : "");
  return option_line("--model DIR", model_line) +
         option_line("--layout NAME", "auto (default), hf or open_clip: which weight file of the folder to load") +
         option_line("--threads N", "compute threads (default: all cores)") +
         option_line("--batch-size N", fmt::format("images per forward pass (default {})", defaults.batch_size)) +
         option_line("--max-pixels N",
                     fmt::format("refuse images with more pixels (default {}, Pillow's limit)", defaults.max_image_pixels)) +
         precision;
}

Precision precision_option(const Args& args) {
  const std::string name = args.last("precision").value_or("fp32");
  const std::optional<Precision> precision = precision_from_name(name);
  if (!precision) throw Error("--precision must be fp32 or bf16, got '" + name + "'");
  return *precision;
}

ClipOptions engine_options(const Args& args) {
  ClipOptions options;
  options.threads = args.non_negative_int("threads", options.threads);
  options.batch_size = args.positive_int("batch-size", options.batch_size);
  options.precision = precision_option(args);
  if (auto limit = args.last("max-pixels")) {
    std::size_t used = 0;
    unsigned long long value = 0;
    try {
      value = std::stoull(*limit, &used);
    } catch (const std::exception&) {
    }
    if (value == 0 || used != limit->size()) throw Error("--max-pixels expects a positive integer, got '" + *limit + "'");
    options.max_image_pixels = value;
  }
  const std::string layout = args.last("layout").value_or("auto");
  if (layout == "auto") options.layout = WeightLayout::Auto;
  else if (layout == "hf") options.layout = WeightLayout::HuggingFace;
  else if (layout == "open_clip") options.layout = WeightLayout::OpenClip;
  else throw Error("--layout must be auto, hf or open_clip, got '" + layout + "'");
  return options;
}

std::vector<OptionSpec> with_descriptor_options(std::vector<OptionSpec> options) {
  for (const char* name : {"labels", "extra-labels", "prompt", "top-k", "room-labels", "room-prompt", "room-candidates",
                           "theta", "llm-url", "llm-model", "llm-api", "llm-samples", "llm-temperature", "embed-url",
                           "embed-model", "server-deadline", "config"})
    options.push_back({name, true});
  return options;
}

std::string descriptor_help() {
  const MapBuildOptions d;
  return option_line("--labels FILE",
                     "the object label list, one per line (default: data/coco_labels.txt and\n"
                     "                     data/indoor_labels.txt)") +
         option_line("--extra-labels FILE", "labels added to the list; repeatable") +
         option_line("--prompt TEXT",
                     fmt::format("CLIP prompt of object and room labels, {{}} is the label (default \"{}\")", d.prompt)) +
         option_line("--top-k N", fmt::format("objects per descriptor (default {})", d.top_k)) +
         option_line("--room-labels FILE", "the built-in room proposer's vocabulary (default data/room_labels.txt)") +
         option_line("--room-prompt TEXT",
                     fmt::format("the room proposer's prompt, {{l1}}..{{l9}} or {{objects}} are the top objects\n"
                                 "                     (default \"{}\")",
                                 d.room_prompt)) +
         option_line("--room-candidates N",
                     fmt::format("room labels the proposer offers CLIP per image (default {})", d.room_candidates)) +
         option_line("--theta X",
                     fmt::format("room similarity threshold θ of eq. 4 (default {}; 1 turns the room term off)", fixed(d.theta))) +
         option_line("--llm-url URL",
                     "propose rooms with a language model on this OpenAI-compatible server\n"
                     "                     (llama-server, Ollama, vLLM, OpenAI: http://127.0.0.1:8080, /v1 optional);\n"
                     "                     the API key comes from FMLOC_LLM_API_KEY (else OPENAI_API_KEY); answers are\n"
                     "                     cached in the map; the built-in proposer answers where the model names no room") +
         option_line("--llm-model NAME", "the server's model (required with --llm-url)") +
         option_line("--llm-api NAME", fmt::format("completions or chat (default {})", d.llm.api)) +
         option_line("--llm-samples N", fmt::format("completions per image (default {})", d.llm.samples)) +
         option_line("--llm-temperature T", fmt::format("sampling temperature (default {})", fixed(d.llm.temperature))) +
         option_line("--embed-url URL",
                     "take e(room) of eq. 4 from this server's /v1/embeddings (as the paper took\n"
                     "                     GPT-3's) instead of CLIP's text encoder; cached in the map") +
         option_line("--embed-model NAME", "the embedding model (required with --embed-url)") +
         option_line("--server-deadline S",
                     fmt::format("seconds a request to those servers may take, answer included (default {})",
                                 fixed(kDefaultServerDeadline))) +
         option_line("--config FILE",
                     "a TOML file of these options, keys named like the long flags\n"
                     "                     (llm-url = \"http://...\"); the command line wins");
}

MapBuildOptions map_build_options(const Args& args) {
  MapBuildOptions o;
  o.model = args.required("model");
  o.labels = read_object_labels(args);
  o.prompt = args.last("prompt").value_or(o.prompt);
  o.top_k = args.positive_int("top-k", o.top_k);
  o.room_prompt = args.last("room-prompt").value_or(o.room_prompt);
  if (const auto file = args.last("room-labels")) o.room_labels = read_label_file(*file);
  o.room_candidates = args.positive_int("room-candidates", o.room_candidates);
  o.theta = args.number("theta", o.theta);
  o.llm.url = args.last("llm-url").value_or("");
  o.llm.model = args.last("llm-model").value_or("");
  o.llm.api = args.last("llm-api").value_or(o.llm.api);
  o.llm.samples = args.positive_int("llm-samples", o.llm.samples);
  o.llm.temperature = args.number("llm-temperature", o.llm.temperature);
  o.embeddings.url = args.last("embed-url").value_or("");
  o.embeddings.model = args.last("embed-model").value_or("");
  o.server_deadline_s = args.number("server-deadline", o.server_deadline_s);
  o.rebuild = args.flag("rebuild");
  o.local_features = !args.flag("no-local-features");
  o.engine = engine_options(args);
  o.on_progress = progress_lines("map build");
  return o;
}

std::vector<OptionSpec> with_match_options(std::vector<OptionSpec> options) {
  for (const char* name : {"top-k", "theta"}) options.push_back({name, true});
  return options;
}

std::string match_help() {
  return option_line("--top-k N", "objects per descriptor when matching (default: the map's)") +
         option_line("--theta X", "room threshold θ (default: the map's; 1 turns the room term off)");
}

std::vector<OptionSpec> with_landmark_filter_options(std::vector<OptionSpec> options) {
  for (const char* name : {"landmark-rule", "landmark-empty"}) options.push_back({name, true});
  return options;
}

std::string landmark_filter_help() {
  const LocalizerOptions d;
  return option_line("--landmark-rule R",
                     fmt::format("how landmarks filter a descriptor (default: the landmark file's, else {}):\n"
                                 "                     intersect drops the other labels of each top-k, nothing moves up;\n"
                                 "                     restrict takes the softmax and top-k over the landmarks alone",
                                 landmark_rule_name(d.landmark_rule))) +
         option_line("--landmark-empty E",
                     fmt::format("a descriptor the landmarks leave without an object: fallback (the\n"
                                 "                     unfiltered one), room (the room term alone) or unknown (the query\n"
                                 "                     is unknown) (default {})",
                                 landmark_empty_name(d.landmark_empty)));
}

std::vector<OptionSpec> with_ranking_options(std::vector<OptionSpec> options) {
  for (const char* name : {"top-n", "min-score", "landmarks", "mode", "local-candidates", "local-scores"})
    options.push_back({name, true});
  options.push_back({"online", false});
  options.push_back({"local-scores-are-distances", false});
  return with_landmark_filter_options(with_match_options(std::move(options)));
}

std::string ranking_help() {
  const LocalizerOptions d;
  return option_line("--top-n N", fmt::format("references per query (default {})", d.top_n)) +
         option_line("--min-score S", "below this best score a query is \"unknown\" (default: never)") + match_help() +
         option_line("--landmarks FILE", "filter each descriptor's labels by this landmark list (fmloc landmarks learn)") +
         landmark_filter_help() +
         option_line("--mode M", fmt::format("semantic, local, joint or clip-global (default {})", match_mode_name(d.mode))) +
         option_line("--online", "joint: normalize S_pat by the running maximum over the queries so far") +
         option_line("--local-candidates K",
                     fmt::format("references verified per query: top K by cosine and top K by S_sem\n"
                                 "                     (default {})",
                                 d.local_candidates)) +
         option_line("--local-scores FILE",
                     "S_pat from another program (Patch-NetVLAD, NetVLAD) instead of ORB: CSV\n"
                     "                     with a header row of reference image names and a first column of query image\n"
                     "                     names, or .npy of shape (queries, references) in poses.csv order; scores >= 0,\n"
                     "                     higher is better; every reference is then a candidate") +
         option_line("--local-scores-are-distances", "the file holds distances d; S_pat = 1 / (1 + d)");
}

std::vector<OptionSpec> with_filter_options(std::vector<OptionSpec> options, bool with_temperature) {
  for (const char* name : {"filter", "filter-motion"}) options.push_back({name, true});
  if (with_temperature) options.push_back({"filter-temperature", true});
  return options;
}

std::string filter_help(bool with_temperature) {
  const TrajectoryOptions d;
  return option_line("--filter F",
                     "none (default), hmm or hmm-smooth: filter the scores along the query path, an\n"
                     "                     HMM over the map's references (hmm: forward, frame t uses frames <= t;\n"
                     "                     hmm-smooth: forward-backward over the whole sequence); score is then\n"
                     "                     the posterior. Frames are taken in time order; a VPR-datasets folder,\n"
                     "                     which has none, is refused") +
         option_line("--filter-motion M",
                     fmt::format("metres the camera moves per frame, the transitions' sigma (default {};\n"
                                 "                     without reference poses: references along the map's order)",
                                 fixed(d.filter_motion_m))) +
         (with_temperature ? option_line("--filter-temperature T",
                                         "tau of the likelihoods exp(score / tau), in the mode's score units\n"
                                         "                     (default: the mode's, above; calibrate it for a real model)")
                           : std::string());
}

namespace {

SequenceFilter parse_filter_flag(const std::string& value) {
  try {
    return parse_sequence_filter(value);
  } catch (const Error& e) {
    throw Error(std::string("--filter: ") + e.what());
  }
}

}  // namespace

TrajectoryOptions trajectory_options(const Args& args) {
  TrajectoryOptions o;
  if (const auto filter = args.last("filter")) o.filter = parse_filter_flag(*filter);
  o.filter_motion_m = args.number("filter-motion", o.filter_motion_m);
  if (args.last("filter-temperature")) o.filter_temperature = args.number("filter-temperature", 0);
  return o;
}

std::vector<SequenceFilter> sequence_filters(const Args& args) {
  std::vector<SequenceFilter> filters;
  for (const std::string& value : args.all("filter")) filters.push_back(parse_filter_flag(value));
  return filters;
}

std::vector<std::size_t> filter_order(const Sequence& sequence) {
  try {
    return time_order(sequence);
  } catch (const Error& e) {
    throw Error(std::string("--filter: ") + e.what());
  }
}

std::vector<OptionSpec> with_server_options(std::vector<OptionSpec> options) {
  for (const char* name : {"llm-url", "embed-url", "answer-cache", "server-deadline", "config"})
    options.push_back({name, true});
  return options;
}

std::string server_help() {
  return option_line("--llm-url URL",
                     "the map's language-model server, or where it is now: a server the map names is\n"
                     "                     asked only when given here (it gets the API key and the queries' labels);\n"
                     "                     without it the answers cached in the map and --answer-cache serve") +
         option_line("--embed-url URL", "the same for the map's embedding server") +
         option_line("--server-deadline S",
                     fmt::format("seconds a request to those servers may take (default {})", fixed(kDefaultServerDeadline))) +
         option_line("--answer-cache FILE",
                     "where new answers of those servers are kept (the map itself is never written;\n"
                     "                     default $XDG_CACHE_HOME/fmloc/answers.sqlite, else ~/.cache/fmloc/answers.sqlite)") +
         option_line("--config FILE", "a TOML file of these options, keys named like the long flags");
}

LocalizerOptions localizer_options(const Args& args, const std::string& command, const Sequence* queries) {
  LocalizerOptions o;
  o.top_n = args.positive_int("top-n", o.top_n);
  if (args.last("min-score")) o.min_score = args.number("min-score", 0);
  if (args.last("top-k")) o.top_k = args.positive_int("top-k", 0);
  if (args.last("theta")) o.theta = args.number("theta", 0);
  std::optional<LandmarkRule> rule;
  if (const auto name = args.last("landmark-rule")) rule = parse_flag("--landmark-rule", *name, parse_landmark_rule);
  if (const auto name = args.last("landmark-empty"))
    o.landmark_empty = parse_flag("--landmark-empty", *name, parse_landmark_empty);
  if (const auto file = args.last("landmarks")) {
    const LandmarkFile landmarks = read_landmark_file(*file);
    if (rule && *rule != landmarks.rule)
      throw Error(fmt::format("--landmark-rule {} differs from the rule {} was learned with ({})",
                              landmark_rule_name(*rule), *file, landmark_rule_name(landmarks.rule)));
    o.landmarks = landmarks.landmarks;
    rule = landmarks.rule;
  }
  o.landmark_rule = rule.value_or(o.landmark_rule);
  if (const auto mode = args.last("mode")) o.mode = parse_flag("--mode", *mode, parse_match_mode);
  o.local_candidates = args.positive_int("local-candidates", o.local_candidates);
  if (const auto file = args.last("local-scores")) {
    o.local_scores.file = *file;
    if (queries)
      for (const Frame& f : queries->frames) o.local_scores.query_names.push_back(f.name);
  }
  o.local_scores.are_distances = args.flag("local-scores-are-distances");
  o.model = args.last("model");
  o.llm_url = args.last("llm-url");
  o.embedding_url = args.last("embed-url");
  o.server_deadline_s = args.number("server-deadline", o.server_deadline_s);
  o.answer_cache = args.last("answer-cache").value_or(user_answer_cache().string());
  o.engine = engine_options(args);
  o.allow_precision_mismatch = args.flag("allow-precision-mismatch");
  o.on_progress = progress_lines(command);
  return o;
}

Sequence read_queries(const Map& map, const std::string& dir, bool require_poses) {
  return read_sequence(dir, {.require_poses = require_poses, .require_image_files = map.reads_image_files()});
}

std::string positional_map(const Args& args, const std::string& usage) {
  if (args.positionals().empty()) throw Error("the map file is missing: " + usage);
  return args.positionals().front();
}

int run_subcommand(const std::vector<std::string>& args, const std::string& command, const std::string& subcommand,
                   const std::string& help, int (*run)(const std::vector<std::string>&)) {
  if (!args.empty() && args[0] == subcommand) return run({args.begin() + 1, args.end()});
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    std::fputs(help.c_str(), stdout);
    return 0;
  }
  throw Error(fmt::format("expected the subcommand {} (fmloc {} {} --help)", subcommand, command, subcommand));
}

bool print_help_if_asked(const Args& args, const std::string& help) {
  if (!args.flag("help")) return false;
  std::fputs(help.c_str(), stdout);
  return true;
}

}  // namespace fmloc::cli
