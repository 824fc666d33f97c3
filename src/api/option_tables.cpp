// options.hpp: the table of every options struct of the API. Each row binds a field to its flag,
// keyword, help and check; the struct's initializer is the default.
#include "fmloc/options.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <type_traits>
#include <utility>

#include "fmloc/align.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/hub.hpp"
#include "fmloc/landmarks.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "fmloc/report.hpp"
#include "descriptor/label_list.hpp"

namespace fmloc {

void throw_option_error(std::string_view table, std::string_view field, std::string_view why) {
  throw Error(fmt::format("{}::{} {}", table, field, why));
}

std::string show_option(const OptionValue& value) {
  struct Show {
    std::string operator()(std::monostate) const { return ""; }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t n) const { return std::to_string(n); }
    std::string operator()(double x) const { return fmt::format("{}", x); }
    std::string operator()(const std::string& s) const { return s; }
    std::string operator()(const std::vector<std::string>& v) const { return fmt::format("{}", fmt::join(v, ",")); }
  };
  return std::visit(Show{}, value);
}

namespace {

// ---- Enums by name -----------------------------------------------------------------------------

template <class Enum>
struct Names;

#define FMLOC_ENUM_NAMES(Enum, name_of, parse, ...)                            \
  template <>                                                                  \
  struct Names<Enum> {                                                         \
    static constexpr Enum all[] = {__VA_ARGS__};                               \
    static std::string name(Enum value) { return std::string(name_of(value)); } \
    static Enum from(std::string_view text) { return parse(text); }            \
  };
FMLOC_ENUM_NAMES(WeightLayout, weight_layout_name, parse_weight_layout, WeightLayout::Auto, WeightLayout::HuggingFace,
                 WeightLayout::OpenClip)
FMLOC_ENUM_NAMES(Precision, precision_name, parse_precision, Precision::Fp32, Precision::Bf16)
FMLOC_ENUM_NAMES(MatchMode, match_mode_name, parse_match_mode, MatchMode::Semantic, MatchMode::Local, MatchMode::Joint,
                 MatchMode::ClipGlobal, MatchMode::NetVlad, MatchMode::PatchNetVlad)
FMLOC_ENUM_NAMES(LandmarkRule, landmark_rule_name, parse_landmark_rule, LandmarkRule::Intersect, LandmarkRule::Restrict)
FMLOC_ENUM_NAMES(LandmarkEmpty, landmark_empty_name, parse_landmark_empty, LandmarkEmpty::Fallback, LandmarkEmpty::Room,
                 LandmarkEmpty::Unknown)
FMLOC_ENUM_NAMES(SequenceFilter, sequence_filter_name, parse_sequence_filter, SequenceFilter::None, SequenceFilter::Hmm,
                 SequenceFilter::HmmSmooth)
FMLOC_ENUM_NAMES(LandmarkSearch, landmark_search_name, parse_landmark_search, LandmarkSearch::LeaveOneOut,
                 LandmarkSearch::Greedy)
FMLOC_ENUM_NAMES(LocalScoreOrder, local_score_order_name, parse_local_score_order, LocalScoreOrder::Higher,
                 LocalScoreOrder::Lower)
FMLOC_ENUM_NAMES(LocalSource, local_source_name, parse_local_source, LocalSource::Orb, LocalSource::PatchNetVlad,
                 LocalSource::File)
FMLOC_ENUM_NAMES(PlotPlane, plot_plane_name, parse_plot_plane, PlotPlane::XY, PlotPlane::XZ, PlotPlane::YZ)
FMLOC_ENUM_NAMES(ResultsFormat, results_format_name, parse_results_format, ResultsFormat::Auto, ResultsFormat::Fmloc,
                 ResultsFormat::Csv, ResultsFormat::PatchNetVlad, ResultsFormat::KapturePairs, ResultsFormat::HlocPairs,
                 ResultsFormat::HlocPoses, ResultsFormat::VprPreds)
FMLOC_ENUM_NAMES(GlobalIndexKind, global_index_kind_name, parse_global_index_kind, GlobalIndexKind::Auto,
                 GlobalIndexKind::Exact, GlobalIndexKind::Ivf)
FMLOC_ENUM_NAMES(SearchBy, search_by_name, parse_search_by, SearchBy::Frame, SearchBy::Room)
FMLOC_ENUM_NAMES(SearchLabelScores, search_label_scores_name, parse_search_label_scores, SearchLabelScores::Cosine,
                 SearchLabelScores::Fused)
#undef FMLOC_ENUM_NAMES

template <class Enum>
std::vector<std::string> choice_names() {
  std::vector<std::string> names;
  for (const Enum e : Names<Enum>::all) names.push_back(Names<Enum>::name(e));
  return names;
}

// ---- Values of each field type -----------------------------------------------------------------

// The value type of a field, and whether the field is optional.
template <class T>
struct Unwrapped {
  using type = T;
  static constexpr bool optional = false;
};
template <class T>
struct Unwrapped<std::optional<T>> {
  using type = T;
  static constexpr bool optional = true;
};
template <class T>
struct IsVector : std::false_type {};
template <class T>
struct IsVector<std::vector<T>> : std::true_type {
  using Value = T;
};

[[noreturn]] void wrong_type(const char* expected) { throw Error(fmt::format("must be {}", expected)); }

// One value of a field of type T, to and from an OptionValue.
template <class T>
struct Field {
  static constexpr OptionType type = std::is_same_v<T, bool>        ? OptionType::Flag
                                     : std::is_enum_v<T>            ? OptionType::Choice
                                     : std::is_integral_v<T>        ? OptionType::Integer
                                     : std::is_floating_point_v<T>  ? OptionType::Number
                                     : IsVector<T>::value           ? OptionType::Texts
                                                                    : OptionType::Text;
  static OptionValue get(const T& value) {
    if constexpr (std::is_same_v<T, bool>) return value;
    else if constexpr (std::is_enum_v<T>) return Names<T>::name(value);
    else if constexpr (std::is_integral_v<T>) return static_cast<std::int64_t>(value);
    else if constexpr (std::is_floating_point_v<T>) return static_cast<double>(value);
    else if constexpr (std::is_same_v<T, std::filesystem::path>) return value.string();
    else if constexpr (IsVector<T>::value) {
      std::vector<std::string> texts;
      for (const auto& item : value) texts.push_back(show_option(Field<typename IsVector<T>::Value>::get(item)));
      return texts;
    } else return value;
  }
  static T from(const OptionValue& value) {
    if constexpr (std::is_same_v<T, bool>) {
      if (const bool* b = std::get_if<bool>(&value)) return *b;
      wrong_type("true or false");
    } else if constexpr (std::is_enum_v<T>) {
      if (const std::string* s = std::get_if<std::string>(&value)) return Names<T>::from(*s);
      wrong_type("a name");
    } else if constexpr (std::is_integral_v<T>) {
      std::int64_t n = 0;
      if (const std::int64_t* i = std::get_if<std::int64_t>(&value)) n = *i;
      else if (const std::string* s = std::get_if<std::string>(&value)) {
        if (!parse_integer(*s, n)) throw Error(fmt::format("must be integers, not '{}'", *s));
      } else wrong_type("an integer");
      if (std::is_unsigned_v<T> && n < 0) throw Error(fmt::format("must not be negative, not {}", n));
      if (!std::in_range<T>(n)) throw Error(fmt::format("must be at most {}, not {}", std::numeric_limits<T>::max(), n));
      return static_cast<T>(n);
    } else if constexpr (std::is_floating_point_v<T>) {
      if (const double* x = std::get_if<double>(&value)) return *x;
      if (const std::int64_t* i = std::get_if<std::int64_t>(&value)) return static_cast<T>(*i);
      wrong_type("a number");
    } else if constexpr (IsVector<T>::value) {
      const auto* texts = std::get_if<std::vector<std::string>>(&value);
      if (!texts) wrong_type("a list");
      T out;
      for (const std::string& text : *texts) out.push_back(Field<typename IsVector<T>::Value>::from(text));
      return out;
    } else {
      if (const std::string* s = std::get_if<std::string>(&value)) return T(*s);
      wrong_type("a text");
    }
  }
  static bool parse_integer(const std::string& text, std::int64_t& n) {
    std::size_t used = 0;
    try {
      n = std::stoll(text, &used);
    } catch (const std::exception&) {
      return false;
    }
    return used == text.size();
  }
  static std::vector<std::string> choices() {
    if constexpr (std::is_enum_v<T>) return choice_names<T>();
    else if constexpr (IsVector<T>::value) return Field<typename IsVector<T>::Value>::choices();
    else return {};
  }
};

// What a row says beyond its field: as OptionRow, with the flag and keyword derived from the field
// unless given ("-" for none).
struct Spec {
  std::string flag, keyword, value, help, default_help;
  std::function<std::string(const OptionValue&)> check;
  bool negated = false;
  char separator = 0;
  std::string unset_word;  // an optional field's only
};

std::string dashed(std::string name) {
  std::ranges::replace(name, '_', '-');
  return name;
}

// A row of the field that access(options) gives.
template <class Options, class T, class Access>
OptionRow<Options> row_of(std::string field, Access access, Spec spec) {
  using Value = typename Unwrapped<T>::type;
  constexpr bool optional = Unwrapped<T>::optional;
  OptionRow<Options> r;
  r.flag = spec.flag == "-" ? "" : spec.flag.empty() ? dashed(field) : spec.flag;
  r.keyword = spec.keyword == "-" ? "" : spec.keyword.empty() ? field : spec.keyword;
  r.field = std::move(field);
  r.value = std::move(spec.value);
  r.help = std::move(spec.help);
  r.default_help = std::move(spec.default_help);
  r.unset_word = std::move(spec.unset_word);
  r.type = Field<Value>::type;
  r.optional = optional;
  r.negated = spec.negated;
  r.separator = spec.separator;
  r.choices = Field<Value>::choices();
  r.check = std::move(spec.check);
  r.get = [access](const Options& o) -> OptionValue {
    const T& value = access(const_cast<Options&>(o));
    if constexpr (optional) {
      if (!value) return std::monostate{};
      return Field<Value>::get(*value);
    } else {
      return Field<Value>::get(value);
    }
  };
  r.set = [access](Options& o, const OptionValue& v) {
    T& value = access(o);
    if constexpr (optional) {
      if (std::holds_alternative<std::monostate>(v)) {
        value.reset();
        return;
      }
    }
    value = Field<Value>::from(v);
  };
  return r;
}

template <class Options, class T>
OptionRow<Options> row(std::string field, T Options::*member, Spec spec) {
  return row_of<Options, T>(std::move(field), [member](Options& o) -> T& { return o.*member; }, std::move(spec));
}

// A row of a field of a member struct, named as the outer struct's (LocalizerOptions::local_scores.file).
template <class Options, class Inner, class T>
OptionRow<Options> row(std::string field, Inner Options::*member, T Inner::*inner, Spec spec) {
  return row_of<Options, T>(std::move(field), [member, inner](Options& o) -> T& { return (o.*member).*inner; },
                            std::move(spec));
}

// The rows of an inner struct's table as rows of the outer one, through `member`; field, flag and
// keyword get the prefixes.
template <class Options, class Inner>
std::vector<OptionRow<Options>> nested(Inner Options::*member, const std::string& field_prefix,
                                       const std::string& flag_prefix, const std::string& keyword_prefix) {
  std::vector<OptionRow<Options>> rows;
  for (const OptionRow<Inner>& inner : option_table<Inner>().rows) {
    OptionRow<Options> r;
    static_cast<OptionInfo&>(r) = inner;
    r.field = field_prefix + inner.field;
    r.flag = inner.flag.empty() ? "" : flag_prefix + inner.flag;
    r.keyword = inner.keyword.empty() ? "" : keyword_prefix + inner.keyword;
    r.get = [member, get = inner.get](const Options& o) { return get(o.*member); };
    r.set = [member, set = inner.set](Options& o, const OptionValue& v) { set(o.*member, v); };
    rows.push_back(std::move(r));
  }
  return rows;
}

template <class Options>
std::vector<OptionRow<Options>> join(std::vector<std::vector<OptionRow<Options>>> parts) {
  std::vector<OptionRow<Options>> rows;
  for (auto& part : parts) std::ranges::move(part, std::back_inserter(rows));
  return rows;
}

// SequenceOptions::skip_unmatched_tum_frames, and the options that pass it on.
Spec skip_unposed_spec() {
  return {.flag = "skip-unposed",
          .help = "drop the TUM images without a ground-truth pose within 20 ms (listed once on\n"
                  "stderr) instead of failing"};
}

// ---- Checks ------------------------------------------------------------------------------------

double number_of(const OptionValue& v) {
  if (const double* x = std::get_if<double>(&v)) return *x;
  if (const std::int64_t* n = std::get_if<std::int64_t>(&v)) return static_cast<double>(*n);
  return std::nan("");
}
bool unset(const OptionValue& v) { return std::holds_alternative<std::monostate>(v); }

auto at_least(std::int64_t least, std::string words = "") {
  return [least, words](const OptionValue& v) -> std::string {
    if (unset(v) || std::get<std::int64_t>(v) >= least) return "";
    if (!words.empty()) return fmt::format("must be {}, not {}", words, std::get<std::int64_t>(v));
    return fmt::format("must be at least {}, not {}", least, std::get<std::int64_t>(v));
  };
}
auto finite(std::string words = "must be a finite number") {
  return [words](const OptionValue& v) -> std::string { return unset(v) || std::isfinite(number_of(v)) ? "" : words; };
}
auto positive(std::string words = "must be positive") {
  return [words](const OptionValue& v) -> std::string { return unset(v) || number_of(v) > 0 ? "" : words; };
}
auto a_number() {
  return [](const OptionValue& v) -> std::string { return unset(v) || !std::isnan(number_of(v)) ? "" : "must be a number"; };
}

auto metres_per_frame() {
  return [](const OptionValue& v) -> std::string {
    if (unset(v)) return "";
    const double m = number_of(v);
    return m > 0 && std::isfinite(m) ? "" : fmt::format("must be a positive number of metres per frame, not {}", m);
  };
}
auto positive_integers() {
  return [](const OptionValue& v) -> std::string {
    for (const std::string& n : std::get<std::vector<std::string>>(v))
      if (std::stoll(n) < 1) return fmt::format("must be positive integers, not {}", n);
    return "";
  };
}

// The rows every engine's options share: --threads and --max-pixels.
template <class Options>
OptionRow<Options> threads_row(int Options::*field) {
  return row("threads", field,
             {.value = "N", .help = "compute threads", .default_help = "0: all cores", .check = at_least(0, "0 (all cores) or more")});
}
template <class Options>
OptionRow<Options> max_pixels_row(std::uint64_t Options::*field) {
  return row("max_image_pixels", field,
             {.flag = "max-pixels",
              .value = "N",
              .help = "refuse images with more pixels (decompression bombs; the default is Pillow's limit)",
              .check = at_least(1)});
}

const std::string kMapsModel = "where the map's model is now, if it moved (the same model)";

}  // namespace

// ---- The tables --------------------------------------------------------------------------------

template <>
const OptionTable<ClipOptions>& option_table() {
  static const OptionTable<ClipOptions> table{
      "ClipOptions",
      {
          row("layout", &ClipOptions::layout,
              {.value = "NAME", .help = "which weight file of the model folder to load: auto, hf or open_clip"}),
          threads_row(&ClipOptions::threads),
          row("batch_size", &ClipOptions::batch_size,
              {.value = "N", .help = "images per forward pass", .check = [](const OptionValue& v) -> std::string {
                 const std::int64_t n = std::get<std::int64_t>(v);
                 return n >= 1 && n <= kMaxClipBatch ? "" : fmt::format("must be 1 to {}, not {}", kMaxClipBatch, n);
               }}),
          max_pixels_row(&ClipOptions::max_image_pixels),
          row("precision", &ClipOptions::precision,
              {.value = "P",
               .help = "fp32 or bf16: bf16 stores the dense layers' weights in bfloat16 and runs\n"
                       "their products in bf16 (needs a CPU with avx512_bf16 or AMX)"}),
      }};
  return table;
}

template <>
const OptionTable<LlmOptions>& option_table() {
  static const OptionTable<LlmOptions> table{
      "LlmOptions",
      {
          row("url", &LlmOptions::url,
              {.value = "URL",
               .help = "propose rooms with a language model on this OpenAI-compatible server\n"
                       "(llama-server, Ollama, vLLM, OpenAI: http://127.0.0.1:8080, /v1 optional);\n"
                       "the API key comes from FMLOC_LLM_API_KEY (else OPENAI_API_KEY)"}),
          row("model", &LlmOptions::model, {.value = "NAME", .help = "the server's model (required with --llm-url)"}),
          row("api", &LlmOptions::api, {.value = "NAME", .help = "completions or chat"}),
          row("samples", &LlmOptions::samples, {.value = "N", .help = "completions per image", .check = at_least(1)}),
          row("temperature", &LlmOptions::temperature,
              {.value = "T", .help = "sampling temperature", .check = [](const OptionValue& v) -> std::string {
                 const double t = number_of(v);
                 return t >= 0 && std::isfinite(t) ? "" : fmt::format("must be 0 or more, not {}", t);
               }}),
      }};
  return table;
}

template <>
const OptionTable<EmbeddingServerOptions>& option_table() {
  static const OptionTable<EmbeddingServerOptions> table{
      "EmbeddingServerOptions",
      {
          row("url", &EmbeddingServerOptions::url,
              {.value = "URL",
               .help = "take e(room) of eq. 4 from this server's /v1/embeddings (as the paper took\n"
                       "GPT-3's) instead of CLIP's text encoder; cached in the map"}),
          row("model", &EmbeddingServerOptions::model,
              {.value = "NAME", .help = "the embedding model (required with --embed-url)"}),
      }};
  return table;
}

template <>
const OptionTable<MapBuildOptions>& option_table() {
  static const OptionTable<MapBuildOptions> table{
      "MapBuildOptions",
      join<MapBuildOptions>({
          {
              row("model", &MapBuildOptions::model,
                  {.value = "DIR",
                   .help = "CLIP model folder (Hugging Face or OpenCLIP layout) or a pulled hub repository id, or\n"
                           "synthetic:office-floor for the simulated sensor of the synthetic world (see fmloc demo)"}),
              row("labels", &MapBuildOptions::labels,
                  {.value = "FILE",
                   .help = "the object label list, one per line",
                   .default_help = "data/coco_labels.txt and data/indoor_labels.txt"}),
              row("prompt", &MapBuildOptions::prompt,
                  {.value = "TEXT", .help = "CLIP prompt of object and room labels, {} is the label"}),
              row("top_k", &MapBuildOptions::top_k, {.value = "N", .help = "objects per descriptor", .check = at_least(1)}),
              row("room_prompt", &MapBuildOptions::room_prompt,
                  {.value = "TEXT",
                   .help = "the room proposer's prompt, {l1}..{l9} or {objects} are the top objects"}),
              row("room_labels", &MapBuildOptions::room_labels,
                  {.value = "FILE",
                   .help = "the built-in room proposer's vocabulary, one per line",
                   .default_help = "data/room_labels.txt"}),
              row("room_candidates", &MapBuildOptions::room_candidates,
                  {.value = "N", .help = "room labels the proposer offers CLIP per image", .check = at_least(1)}),
              row("theta", &MapBuildOptions::theta,
                  {.value = "X", .help = "room similarity threshold θ of eq. 4 (1 turns the room term off)", .check = finite()}),
          },
          nested(&MapBuildOptions::llm, "llm.", "llm-", "llm_"),
          nested(&MapBuildOptions::embeddings, "embeddings.", "embed-", "embedding_"),
          {
              row("server_deadline_s", &MapBuildOptions::server_deadline_s,
                  {.flag = "server-deadline",
                   .value = "S",
                   .help = "seconds a request to those servers may take, answer included",
                   .check = positive()}),
              row("rebuild", &MapBuildOptions::rebuild,
                  {.help = "start the map over when it holds descriptors of other settings"}),
              row("skip_unmatched_tum_frames", &MapBuildOptions::skip_unmatched_tum_frames, skip_unposed_spec()),
              row("local_features", &MapBuildOptions::local_features,
                  {.flag = "no-local-features",
                   .help = "skip the ORB keypoints local and joint matching verify against (they are\n"
                           "extracted by default; the same build without this flag adds them later)",
                   .negated = true}),
              row("shard", &MapBuildOptions::shard,
                  {.value = "K/N",
                   .help = "describe only shard K (0..N-1) of N, the frames split by a hash of their name, into\n"
                           "a map part for fmloc map merge; auto: K and N from a Slurm job array",
                   .default_help = "the whole sequence"}),
              row("netvlad", &MapBuildOptions::netvlad,
                  {.value = "CHECKPOINT",
                   .help = "a Patch-NetVLAD checkpoint (official format): store each frame's NetVLAD and\n"
                           "patch descriptors too, for --mode netvlad and patchnetvlad (the same build\n"
                           "with it adds them to a map built without)"}),
              row("patchnetvlad_config", &MapBuildOptions::patchnetvlad_config,
                  {.value = "C", .help = "with --netvlad: performance, speed, storage or an .ini file"}),
          },
          nested(&MapBuildOptions::index, "index.", "", "index_"),
          nested(&MapBuildOptions::engine, "engine.", "", ""),
      })};
  return table;
}

template <>
const OptionTable<GlobalIndexOptions>& option_table() {
  static const OptionTable<GlobalIndexOptions> table{
      "GlobalIndexOptions",
      {
          row("kind", &GlobalIndexOptions::kind,
              {.flag = "index",
               .value = "K",
               .help = "auto, exact or ivf: how the image-embedding top (clip-global, local and joint\n"
                       "candidates) is found: every reference, or the map's stored index (fmloc map\n"
                       "index); auto: the index from --index-exact-below references on"}),
          row("exact_below", &GlobalIndexOptions::exact_below,
              {.flag = "index-exact-below",
               .value = "N",
               .help = "maps of fewer references are searched exactly (and map build and merge\n"
                       "store no index or filter transitions for them)",
               .check = at_least(1)}),
          row("nprobe", &GlobalIndexOptions::nprobe,
              {.flag = "index-nprobe",
               .value = "N",
               .help = "index lists searched per query (FAISS's default: 1)",
               .check = at_least(1)}),
          row("nlist", &GlobalIndexOptions::nlist,
              {.flag = "index-nlist",
               .value = "N",
               .help = "lists of an index built (FAISS's guide: 4 to 16 sqrt(references))",
               .default_help = "0: sqrt(references)",
               .check = at_least(0)}),
      }};
  return table;
}

template <>
const OptionTable<MapMergeOptions>& option_table() {
  static const OptionTable<MapMergeOptions> table{
      "MapMergeOptions",
      join<MapMergeOptions>({
          {
              row("allow_missing", &MapMergeOptions::allow_missing,
                  {.help = "merge the parts given although some shards are missing"}),
          },
          nested(&MapMergeOptions::index, "index.", "", "index_"),
      })};
  return table;
}

template <>
const OptionTable<AddLabelsOptions>& option_table() {
  static const OptionTable<AddLabelsOptions> table{
      "AddLabelsOptions",
      join<AddLabelsOptions>({
          {
              row("model", &AddLabelsOptions::model, {.value = "DIR", .help = kMapsModel}),
              row("allow_precision_mismatch", &AddLabelsOptions::allow_precision_mismatch,
                  {.help = "encode at another --precision than the map was built at"}),
              row("labels_source", &AddLabelsOptions::labels_source,
                  {.flag = "-", .help = "where the labels come from, for messages"}),
          },
          nested(&AddLabelsOptions::engine, "engine.", "", ""),
      })};
  return table;
}

template <>
const OptionTable<LocalizerOptions>& option_table() {
  static const OptionTable<LocalizerOptions> table{
      "LocalizerOptions",
      join<LocalizerOptions>({
          {
              row("top_n", &LocalizerOptions::top_n, {.value = "N", .help = "references per query", .check = at_least(1)}),
              row("min_score", &LocalizerOptions::min_score,
                  {.value = "S", .help = "below this best score a query is \"unknown\"", .default_help = "never",
                   .check = a_number()}),
              row("top_k", &LocalizerOptions::top_k,
                  {.value = "N", .help = "objects per descriptor when matching", .default_help = "the map's",
                   .check = at_least(1)}),
              row("theta", &LocalizerOptions::theta,
                  {.value = "X", .help = "room threshold θ (1 turns the room term off)", .default_help = "the map's",
                   .check = finite()}),
              row("landmarks", &LocalizerOptions::landmarks,
                  {.value = "FILE", .help = "filter each descriptor's labels by this landmark list (fmloc landmarks learn)"}),
              row("landmark_rule", &LocalizerOptions::landmark_rule,
                  {.value = "R",
                   .help = "how landmarks filter a descriptor (the landmark file's rule wins):\n"
                           "intersect drops the other labels of each top-k, nothing moves up;\n"
                           "restrict takes the softmax and top-k over the landmarks alone"}),
              row("landmark_empty", &LocalizerOptions::landmark_empty,
                  {.value = "E",
                   .help = "a descriptor the landmarks leave without an object: fallback (the\n"
                           "unfiltered one), room (the room term alone) or unknown (the query\n"
                           "is unknown)"}),
              row("mode", &LocalizerOptions::mode,
                  {.value = "M", .help = "semantic, local, joint, clip-global, netvlad or patchnetvlad"}),
              row("patchnetvlad_candidates", &LocalizerOptions::patchnetvlad_candidates,
                  {.value = "N",
                   .help = "patchnetvlad: NetVLAD candidates reranked per query",
                   .default_help = "the map's configuration's largest n_values_all",
                   .check = at_least(1)}),
              row("local_candidates", &LocalizerOptions::local_candidates,
                  {.value = "K",
                   .help = "references verified per query: top K by cosine and top K by S_sem",
                   .check = at_least(1)}),
              row("local_source", &LocalizerOptions::local_source,
                  {.value = "S",
                   .help = "local, joint: where S_pat comes from: orb (the map's keypoints), patchnetvlad\n"
                           "(the map's descriptors: I_p is its reranked top-1, S_pat its weighted score\n"
                           "-sum w_p raw_p before the z-scores) or file (--local-scores)",
                   .default_help = "file with --local-scores, else orb"}),
              row("local_scores.file", &LocalizerOptions::local_scores, &LocalScoresOptions::file,
                  {.flag = "local-scores",
                   .keyword = "-",
                   .value = "FILE",
                   .help = "S_pat from another program (Patch-NetVLAD, NetVLAD) instead of ORB: CSV\n"
                           "with a header row of reference image names and a first column of query image\n"
                           "names, or .npy of shape (queries, references) in poses.csv order; scores >= 0,\n"
                           "higher is better; every reference is then a candidate. Or some pairs only\n"
                           "(each query's candidates): CSV with the header query,reference,score, or a\n"
                           "1-D .npy with --local-scores-pairs; the pairs left out are no candidates"}),
              row("local_scores.are_distances", &LocalizerOptions::local_scores, &LocalScoresOptions::are_distances,
                  {.flag = "local-scores-are-distances",
                   .keyword = "local_scores_are_distances",
                   .help = "the file holds distances d; S_pat = 1 / (1 + d)"}),
              row("local_scores.order", &LocalizerOptions::local_scores, &LocalScoresOptions::order,
                  {.flag = "local-scores-order",
                   .keyword = "local_scores_order",
                   .value = "O",
                   .help = "higher or lower: which scores are better; lower takes S_pat = max - s, the\n"
                           "maximum over the file (scores of any sign, as Patch-NetVLAD's)"}),
              row("local_scores.pairs", &LocalizerOptions::local_scores, &LocalScoresOptions::pairs,
                  {.flag = "local-scores-pairs",
                   .keyword = "local_scores_pairs",
                   .value = "FILE",
                   .help = "the pairs of a 1-D .npy of --local-scores, in hloc's pairs format\n"
                           "(\"query reference\" per line, in the array's order)"}),
          },
          {
              row("model", &LocalizerOptions::model, {.value = "DIR", .help = kMapsModel}),
              row("netvlad", &LocalizerOptions::netvlad,
                  {.value = "CHECKPOINT", .help = "where the map's Patch-NetVLAD checkpoint is now, if it moved"}),
              row("llm_url", &LocalizerOptions::llm_url,
                  {.value = "URL",
                   .help = "the map's language-model server, or where it is now: a server the map names is\n"
                           "asked only when given here (it gets the API key and the queries' labels);\n"
                           "without it the answers cached in the map and --answer-cache serve"}),
              row("embedding_url", &LocalizerOptions::embedding_url,
                  {.flag = "embed-url", .value = "URL", .help = "the same for the map's embedding server"}),
              row("server_deadline_s", &LocalizerOptions::server_deadline_s,
                  {.flag = "server-deadline", .value = "S", .help = "seconds a request to those servers may take",
                   .check = positive()}),
              row("answer_cache", &LocalizerOptions::answer_cache,
                  {.value = "FILE",
                   .help = "where new answers of those servers are kept (the map itself is never written)",
                   .default_help = "$XDG_CACHE_HOME/fmloc/answers.sqlite, else ~/.cache/fmloc/answers.sqlite"}),
              row("allow_precision_mismatch", &LocalizerOptions::allow_precision_mismatch,
                  {.help = "encode at another --precision than the map was built at"}),
              row("map_connections", &LocalizerOptions::map_connections,
                  {.value = "FILE",
                   .help = "several maps: where two join, a CSV of map_a,frame_a,map_b,frame_b (maps by\n"
                           "file name); the filter moves between maps only at these pairs of frames"}),
          },
          nested(&LocalizerOptions::index, "index.", "", "index_"),
          nested(&LocalizerOptions::engine, "engine.", "", ""),
      })};
  return table;
}

template <>
const OptionTable<TrajectoryOptions>& option_table() {
  static const OptionTable<TrajectoryOptions> table{
      "TrajectoryOptions",
      {
          row("filter", &TrajectoryOptions::filter,
              {.value = "F",
               .help = "none, hmm or hmm-smooth: filter the scores along the query path, an\n"
                       "HMM over the map's references (hmm: forward, frame t uses frames <= t;\n"
                       "hmm-smooth: forward-backward over the whole sequence); score is then\n"
                       "the posterior. Frames are taken in time order; a VPR-datasets folder,\n"
                       "which has none, is refused"}),
          row("filter_motion_m", &TrajectoryOptions::filter_motion_m,
              {.flag = "filter-motion",
               .value = "M",
               .help = "metres the camera moves per frame, the transitions' sigma (without\n"
                       "reference poses: references along the map's order); auto: the median\n"
                       "step between consecutive references of the map (without poses: 1), the\n"
                       "query run's where both were taken at the same rate",
               .check = metres_per_frame(),
               .unset_word = "auto"}),
          row("filter_temperature", &TrajectoryOptions::filter_temperature,
              {.value = "T",
               .help = "tau of the likelihoods exp(score / tau), in the mode's score units\n"
                       "(calibrate it for a real model)",
               .default_help = "the mode's",
               .check = [](const OptionValue& v) -> std::string {
                 if (unset(v)) return "";
                 const double t = number_of(v);
                 return t > 0 && std::isfinite(t) ? "" : fmt::format("must be a positive number, not {}", t);
               }}),
      }};
  return table;
}

template <>
const OptionTable<SearchOptions>& option_table() {
  static const OptionTable<SearchOptions> table{
      "SearchOptions",
      {
          row("top", &SearchOptions::top, {.value = "N", .help = "results per text", .check = at_least(1)}),
          row("by", &SearchOptions::by, {.value = "B", .help = "frame or room: what is ranked"}),
          row("prompt", &SearchOptions::prompt,
              {.value = "TEXT", .help = "CLIP prompt of the texts, {} is the text", .default_help = "the map's"}),
          row("room_frames", &SearchOptions::room_frames,
              {.value = "K", .help = "a room's score: the mean of its best K frames' scores", .check = at_least(1)}),
          row("label_scores", &SearchOptions::label_scores,
              {.value = "S",
               .help = "a text that is one of the map's labels: cosine alone, or fused with the\n"
                       "stored label score (the mean of the two rank percentiles)"}),
      }};
  return table;
}

template <>
const OptionTable<EvalOptions>& option_table() {
  static const OptionTable<EvalOptions> table{
      "EvalOptions",
      {
          row("recall_distance_m", &EvalOptions::recall_distance_m,
              {.flag = "recall-distance", .value = "M", .help = "Recall@N distance threshold in metres (for indoor maps)"}),
          row("recall_ns", &EvalOptions::recall_ns,
              {.flag = "recall-n", .value = "N,N,...", .help = "the N of Recall@N", .check = positive_integers(), .separator = ','}),
          row("results_format", &EvalOptions::results_format,
              {.value = "F",
               .help = "what wrote --results: fmloc (RESULTS.csv), csv (predictions), patchnetvlad,\n"
                       "kapture-pairs, hloc-pairs, hloc-poses (6-DoF estimates) or vpr-preds (a\n"
                       "preds/ folder); auto: told by its first lines (docs/formats.md)"}),
      }};
  return table;
}

template <>
const OptionTable<CompareOptions>& option_table() {
  static const OptionTable<CompareOptions> table{
      "CompareOptions",
      join<CompareOptions>({
          nested(&CompareOptions::eval, "eval.", "", ""),
          {
              row("online", &CompareOptions::online,
                  {.help = "joint: normalize S_pat by the running maximum over the queries so far"}),
              row("top_n", &CompareOptions::top_n,
                  {.flag = "-", .value = "N", .help = "matches kept per query", .default_help = "the localizer's",
                   .check = at_least(1)}),
              row("modes", &CompareOptions::modes,
                  {.flag = "compare-modes",
                   .value = "M",
                   .help = "a mode to compare (the rows, in order); repeatable; by default semantic,\n"
                           "local, joint, clip-global, and netvlad and patchnetvlad on a map with\n"
                           "NetVLAD descriptors",
                   .default_help = "every mode the map has"}),
              row("filters", &CompareOptions::filters,
                  {.flag = "filter", .value = "F", .help = "hmm or hmm-smooth: every mode once more, filtered; repeatable"}),
              row("filter_motion_m", &CompareOptions::filter_motion_m,
                  {.flag = "filter-motion",
                   .value = "M",
                   .help = "metres the camera moves per frame, the transitions' sigma; auto: the\n"
                           "median step between consecutive references of the map",
                   .check = metres_per_frame(),
                   .unset_word = "auto"}),
          },
      })};
  return table;
}

template <>
const OptionTable<LandmarkOptions>& option_table() {
  static const OptionTable<LandmarkOptions> table{
      "LandmarkOptions",
      {
          row("search", &LandmarkOptions::search, {.value = "S", .help = "leave-one-out or greedy"}),
          row("min_gain", &LandmarkOptions::min_gain,
              {.value = "M",
               .help = "metres: the error change that makes a landmark or a step",
               .check = finite("must be a finite number of metres")}),
          row("holdout", &LandmarkOptions::holdout,
              {.value = "F",
               .help = "the share of the queries, the last ones, held out of learning",
               .check = [](const OptionValue& v) -> std::string {
                 const double h = number_of(v);
                 return h >= 0 && h < 1 ? "" : fmt::format("must be at least 0 and below 1, not {}", h);
               }}),
          row("exclude_radius", &LandmarkOptions::exclude_radius,
              {.value = "M",
               .help = "--from-map: metres around a reference it is not matched within",
               .check = [](const OptionValue& v) -> std::string {
                 const double r = number_of(v);
                 return r >= 0 && std::isfinite(r) ? "" : fmt::format("must be 0 or more metres, not {}", r);
               }}),
      }};
  return table;
}

template <>
const OptionTable<LabelSuggestOptions>& option_table() {
  static const OptionTable<LabelSuggestOptions> table{
      "LabelSuggestOptions",
      join<LabelSuggestOptions>({
          nested(&LabelSuggestOptions::llm, "llm.", "llm-", "llm_"),
          {
              row("rooms", &LabelSuggestOptions::rooms,
                  {.value = "FILE", .help = "the room types to ask about, one per line", .default_help = "data/room_labels.txt"}),
              row("per_room", &LabelSuggestOptions::per_room,
                  {.value = "N", .help = "objects asked for and kept per room", .check = at_least(1)}),
              row("prompt", &LabelSuggestOptions::prompt,
                  {.value = "TEXT", .help = "what each room is asked, {room} is the room type and {n} --per-room"}),
              row("known_labels", &LabelSuggestOptions::known_labels,
                  {.flag = "-", .help = "labels the suggestions must not repeat", .default_help = "default_object_labels()"}),
              row("answer_cache", &LabelSuggestOptions::answer_cache,
                  {.value = "FILE",
                   .help = "where answers are kept, so that a second run asks nothing",
                   .default_help = "$XDG_CACHE_HOME/fmloc/answers.sqlite, else ~/.cache/fmloc/answers.sqlite"}),
              row("server_deadline_s", &LabelSuggestOptions::server_deadline_s,
                  {.flag = "server-deadline", .value = "S", .help = "seconds a request may take", .check = positive()}),
          },
      })};
  return table;
}

template <>
const OptionTable<AlignOptions>& option_table() {
  static const OptionTable<AlignOptions> table{
      "AlignOptions",
      {
          row("inlier_distance_m", &AlignOptions::inlier_distance_m,
              {.flag = "inlier-distance",
               .value = "M",
               .help = "a pair agrees with a transform when it puts the query camera within this\n"
                       "distance (reference-frame units) of where the transform does"}),
          row("inlier_angle_deg", &AlignOptions::inlier_angle_deg,
              {.flag = "inlier-angle", .value = "DEG", .help = "and within this angle"}),
          row("similarity", &AlignOptions::similarity,
              {.help = "estimate a scale too (monocular SLAM trajectories); else scale 1"}),
          row("min_inliers", &AlignOptions::min_inliers,
              {.value = "N",
               .help = "an image pair counts when its essential matrix keeps this many matches;\n"
                       "the automatic pair search keeps a query's best reference with this many inliers"}),
          row("query_stride", &AlignOptions::query_stride,
              {.value = "N", .help = "the automatic pair search takes every N-th query frame"}),
      }};
  return table;
}

template <>
const OptionTable<PatchNetVladExtractOptions>& option_table() {
  static const OptionTable<PatchNetVladExtractOptions> table{
      "PatchNetVladExtractOptions",
      {
          threads_row(&PatchNetVladExtractOptions::threads),
          max_pixels_row(&PatchNetVladExtractOptions::max_image_pixels),
      }};
  return table;
}

template <>
const OptionTable<PatchNetVladMatchOptions>& option_table() {
  static const OptionTable<PatchNetVladMatchOptions> table{
      "PatchNetVladMatchOptions",
      {
          threads_row(&PatchNetVladMatchOptions::threads),
      }};
  return table;
}

template <>
const OptionTable<PullOptions>& option_table() {
  static const OptionTable<PullOptions> table{
      "PullOptions",
      {
          row("revision", &PullOptions::revision, {.value = "REV", .help = "branch, tag or commit"}),
          row("local_dir", &PullOptions::local_dir,
              {.flag = "dir", .value = "DIR", .help = "put the files straight into DIR instead of the hub's cache"}),
          row("stall_timeout_s", &PullOptions::stall_timeout_s,
              {.flag = "-", .value = "S", .help = "a request that receives no byte for this long fails", .check = positive()}),
      }};
  return table;
}

template <>
const OptionTable<ReportOptions>& option_table() {
  static const OptionTable<ReportOptions> table{
      "ReportOptions",
      {
          row("plane", &ReportOptions::plane,
              {.value = "P", .help = "the plane of the trajectory plot: xy, xz or yz (first axis right, second up)"}),
          row("gallery_size", &ReportOptions::gallery_size,
              {.flag = "gallery", .value = "N", .help = "show only the worst N queries", .default_help = "all",
               .check = at_least(1)}),
          row("thumbnail_height", &ReportOptions::thumbnail_height,
              {.flag = "-", .value = "PX", .help = "thumbnail height in pixels", .check = at_least(1)}),
      }};
  return table;
}

template <>
const OptionTable<SequenceOptions>& option_table() {
  static const OptionTable<SequenceOptions> table{
      "SequenceOptions",
      {
          row("require_poses", &SequenceOptions::require_poses,
              {.flag = "-", .help = "a sequence without poses is an error"}),
          row("skip_unmatched_tum_frames", &SequenceOptions::skip_unmatched_tum_frames, skip_unposed_spec()),
          row("keep_unmatched_tum_frames", &SequenceOptions::keep_unmatched_tum_frames,
              {.flag = "-", .help = "keep TUM images without a pose within 20 ms, without a pose"}),
          row("require_image_files", &SequenceOptions::require_image_files,
              {.flag = "-", .help = "listed images must exist"}),
      }};
  return table;
}

template <>
const OptionTable<ServeOptions>& option_table() {
  static const OptionTable<ServeOptions> table{
      "ServeOptions",
      {
          row("listen", &ServeOptions::listen,
              {.value = "HOST:PORT", .help = "where to listen (port 0: a free one); beyond loopback --token-file is required"}),
          row("token_file", &ServeOptions::token_file,
              {.value = "FILE", .help = "a file whose first line is the token every route but /healthz needs",
               .default_help = "none, loopback only"}),
          row("image_folder", &ServeOptions::image_folder,
              {.flag = "reference", .value = "DIR",
               .help = "the map's reference sequence: thumbnails show its images only", .default_help = "none"}),
          row("workers", &ServeOptions::workers, {.value = "N", .help = "threads answering connections", .check = at_least(2)}),
          row("queue", &ServeOptions::queue,
              {.value = "N", .help = "connections waiting for a worker; beyond them 503 with Retry-After",
               .check = at_least(0)}),
          row("max_body_bytes", &ServeOptions::max_body_bytes,
              {.flag = "max-body", .value = "BYTES", .help = "largest request body (413 beyond)", .check = at_least(1)}),
          row("read_timeout_s", &ServeOptions::read_timeout_s,
              {.flag = "read-timeout", .value = "S", .help = "seconds a client may take to send a request", .check = positive()}),
          row("write_timeout_s", &ServeOptions::write_timeout_s,
              {.flag = "write-timeout", .value = "S", .help = "seconds a client may take to read an answer", .check = positive()}),
          row("trajectory_idle_s", &ServeOptions::trajectory_idle_s,
              {.flag = "trajectory-idle-s", .value = "S", .help = "a trajectory without frames this long is ended",
               .check = positive()}),
          row("max_trajectories", &ServeOptions::max_trajectories,
              {.value = "N", .help = "trajectories at once (503 beyond)", .check = at_least(1)}),
          row("max_subscribers", &ServeOptions::max_subscribers,
              {.value = "N", .help = "/v1/events streams at once, each holding a worker (below --workers)",
               .check = at_least(0)}),
          row("localizer_variants", &ServeOptions::localizer_variants,
              {.value = "N", .help = "localizers kept for other query options or modes, each loading the model",
               .check = at_least(1)}),
      }};
  return table;
}

namespace {

template <class Options>
void add_flag_names(std::vector<std::pair<std::string, std::string>>& names) {
  const OptionTable<Options>& table = option_table<Options>();
  for (const auto& row : table.rows)
    if (!row.flag.empty()) names.emplace_back(table.name + "::" + row.field, "--" + row.flag);
}

}  // namespace

std::vector<std::pair<std::string, std::string>> option_flag_names() {
  std::vector<std::pair<std::string, std::string>> names;
  add_flag_names<MapBuildOptions>(names);
  add_flag_names<AddLabelsOptions>(names);
  add_flag_names<MapMergeOptions>(names);
  add_flag_names<LocalizerOptions>(names);
  add_flag_names<TrajectoryOptions>(names);
  add_flag_names<SearchOptions>(names);
  add_flag_names<CompareOptions>(names);
  add_flag_names<LandmarkOptions>(names);
  add_flag_names<LabelSuggestOptions>(names);
  add_flag_names<AlignOptions>(names);
  add_flag_names<PatchNetVladMatchOptions>(names);
  add_flag_names<PullOptions>(names);
  add_flag_names<ClipOptions>(names);
  add_flag_names<EvalOptions>(names);
  add_flag_names<GlobalIndexOptions>(names);
  add_flag_names<ReportOptions>(names);
  add_flag_names<SequenceOptions>(names);
  add_flag_names<PatchNetVladExtractOptions>(names);
  add_flag_names<ServeOptions>(names);
  // Names that are not rows of their own: what the matrix or its rows are on the command line.
  names.emplace_back("LocalizerOptions::local_scores.query_names", "the query sequence's names");
  names.emplace_back("LocalizerOptions::local_scores.matrix", "--local-scores");
  names.emplace_back("LocalizerOptions::local_scores", "--local-scores");
  names.emplace_back("AlignOptions::intrinsics", "--intrinsics");
  std::ranges::stable_sort(names, std::greater{}, [](const auto& n) { return n.first.size(); });
  return names;
}

// ---- Checks beyond a row's own ------------------------------------------------------------------

void ClipOptions::check() const { check_options(*this); }

void GlobalIndexOptions::check() const { check_options(*this); }

void PatchNetVladExtractOptions::check() const { check_options(*this); }

void MapBuildOptions::check() const {
  check_options(*this);
  if (!llm.url.empty() && llm.model.empty())
    throw Error("MapBuildOptions::llm.model is required with MapBuildOptions::llm.url (the server's model)");
}

void AddLabelsOptions::check() const { check_options(*this); }

void MapMergeOptions::check() const { check_options(*this); }

void LocalizerOptions::check() const {
  if (match_mode_name(mode) == "?") throw Error("LocalizerOptions::mode: not a MatchMode");
  check_options(*this);
  if (local_scores.are_distances && !local_scores.given())
    throw Error("LocalizerOptions::local_scores.are_distances needs LocalizerOptions::local_scores");
  if (local_scores.order == LocalScoreOrder::Lower && !local_scores.given())
    throw Error("LocalizerOptions::local_scores.order needs LocalizerOptions::local_scores");
  if (local_scores.order == LocalScoreOrder::Lower && local_scores.are_distances)
    throw Error("LocalizerOptions::local_scores.order lower and LocalizerOptions::local_scores.are_distances do not "
                "go together: distances are lower-is-better already, and become 1 / (1 + d)");
  if (!local_scores.pairs.empty() && local_scores.file.empty())
    throw Error("LocalizerOptions::local_scores.pairs needs LocalizerOptions::local_scores.file (a 1-D .npy)");
  if (!local_scores.file.empty() && !local_scores.matrix.empty())
    throw Error("LocalizerOptions::local_scores takes a file or a matrix, not both");
}

void TrajectoryOptions::check() const {
  if (sequence_filter_name(filter) == "?") throw Error("TrajectoryOptions::filter: not a SequenceFilter");
  check_options(*this);
}

void CompareOptions::check() const { check_options(*this); }

void SearchOptions::check() const {
  if (search_by_name(by) == "?") throw Error("SearchOptions::by: not a SearchBy");
  if (search_label_scores_name(label_scores) == "?") throw Error("SearchOptions::label_scores: not a SearchLabelScores");
  check_options(*this);
  if (prompt) try {
      fill_prompt(*prompt, "");
    } catch (const Error& e) {
      throw Error(std::string("SearchOptions::prompt: ") + e.what());
    }
}

void ServeOptions::check() const {
  check_options(*this);
  if (max_subscribers >= workers)
    throw_option_error("ServeOptions", "max_subscribers", fmt::format("must be below ServeOptions::workers ({}), not {}: each "
                                                                     "stream holds a worker", workers, max_subscribers));
}

void LandmarkOptions::check() const {
  check_options(*this);
  if (search == LandmarkSearch::Greedy && min_gain < 0)
    throw Error(fmt::format("LandmarkOptions::min_gain must not be negative for the greedy search, not {}", min_gain));
}

void LabelSuggestOptions::check() const {
  if (llm.url.empty()) throw Error("LabelSuggestOptions::llm.url is required (the language model's server)");
  if (llm.model.empty())
    throw Error("LabelSuggestOptions::llm.model is required with LabelSuggestOptions::llm.url (the server's model)");
  check_options(*this);
  if (prompt.find("{room}") == std::string::npos) throw Error("LabelSuggestOptions::prompt has no {room} for the room type");
}

void PullOptions::check() const { check_options(*this); }

}  // namespace fmloc
