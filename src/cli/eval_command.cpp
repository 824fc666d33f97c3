// fmloc eval: the paper's table for a results file.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>

#include "cli/commands.hpp"
#include "cli/model_options.hpp"
#include "cli/pipeline_options.hpp"
#include "eval/report_writers.hpp"
#include "eval/results_evaluation.hpp"
#include "io/file_io.hpp"

namespace fmloc::cli {
namespace {

const std::string kHelp = std::string(R"(usage: fmloc eval --map MAP --results RESULTS.csv --sequence DIR [options]
       fmloc eval --compare --map MAP --sequence DIR [--results [NAME=]FILE ...] [options]

Prints, per ground-truth room of the queries and in total, the mean (and median) translation error
between each query and its rank-1 reference, the room detection rate (the matched reference's
ground-truth room is the query's), and Recall@N (a reference within the distance among the first
N), as Markdown; writes the same as eval.csv and eval.json.

options:
  --map MAP             the map the results were computed against (reference poses and rooms)
  --results FILE        RESULTS.csv of fmloc localize, or any method's predictions: a CSV with
                        query and reference columns (rank optional; other columns ignored)
  --sequence DIR        the query sequence with ground-truth poses (images are not read)
  --out-dir DIR         where eval.csv and eval.json go (default: the results file's folder)
  --recall-distance M   Recall@N distance threshold in metres (default 1, for indoor maps)
  --recall-n N,N,...    the N of Recall@N (default 1,5,10)
  For a sequence in the VPR-datasets layout (@utm_east@utm_north@ image names) the defaults are
  Recall@1,5,10,20 at 25 m, the standard of outdoor place recognition.

--compare localizes the query images itself with every method of fmloc localize --mode (semantic,
local, joint, clip-global; see fmloc localize --help) and prints one table per room and one of
Recall@N with them side by side, plus a line for each --results file (NAME=FILE names it), so
other methods' predictions compare with fmloc's. Writes compare.json to --out-dir. It takes
localize's matching and model options (--top-k, --theta, --local-candidates, --local-scores,
--online, --model, ...).
)") + kEncoderOptionsHelp;

// A --results value of --compare: "NAME=FILE", or a file named by its path.
std::pair<std::string, std::filesystem::path> named_results(const std::string& value) {
  const std::size_t eq = value.find('=');
  if (eq == std::string::npos || eq == 0) return {value, value};
  return {value.substr(0, eq), value.substr(eq + 1)};
}

// Every method of fmloc localize on the query images, evaluated.
std::vector<std::pair<std::string, EvalResult>> compare_methods(const Args& args, const EvalOptions& eval_options) {
  MapQueries queries = open_map_for_queries(args.required("map"), args);
  const MatchOptions match = match_options(queries.map.settings, args);
  const MapMatcher matcher(queries.map, match, queries.room_embedder());
  const Sequence sequence = queries.read(args.required("sequence"), true);
  const std::unique_ptr<LocalScores> local_scores = local_scores_for(queries.map, sequence, args);
  const std::vector<FrameDescription> descriptions = describe_with_progress(queries, sequence, "eval");
  std::vector<std::vector<float>> query_rooms;
  for (const FrameDescription& d : descriptions) query_rooms.push_back(queries.room_embedding(d));
  RankingOptions ranking = ranking_options(match, args);
  // Deep enough for every Recall@N, unless --top-n says otherwise.
  if (!args.last("top-n")) ranking.top_n = std::max(ranking.top_n, std::ranges::max(eval_options.recall_ns));
  MethodRanker ranker(queries.map, matcher, descriptions, query_rooms, local_scores.get(), ranking,
                      verification_progress("eval"));
  std::vector<MapFrame> references;
  for (const StoredFrame& f : queries.map.frames) references.push_back(f.frame);
  std::vector<std::pair<std::string, EvalResult>> methods;
  for (const Method method : kMethods) {
    std::vector<ResultRow> rows;
    const std::vector<Ranking> rankings = ranker.rank(method);
    for (std::size_t q = 0; q < rankings.size(); ++q) {
      if (rankings[q].empty()) rows.push_back({.query = sequence.frames[q].name});
      for (std::size_t rank = 0; rank < rankings[q].size(); ++rank)
        rows.push_back({.query = sequence.frames[q].name,
                        .rank = static_cast<int>(rank) + 1,
                        .reference = references[rankings[q][rank].reference].name});
    }
    methods.emplace_back(method_name(method),
                         evaluate_results(references, rows, sequence, std::string(method_name(method)), eval_options));
  }
  for (const std::string& value : args.all("results")) {
    const auto [name, file] = named_results(value);
    methods.emplace_back(name, evaluate_results(references, read_results_csv(file), sequence, file.string(), eval_options));
  }
  return methods;
}

std::vector<int> parse_ns(const std::string& text) {
  std::vector<int> ns;
  for (std::size_t start = 0; start <= text.size();) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    std::size_t used = 0;
    int n = 0;
    try {
      n = std::stoi(item, &used);
    } catch (const std::exception&) {
    }
    if (n < 1 || used != item.size()) throw Error("--recall-n expects positive integers separated by commas, got '" + text + "'");
    ns.push_back(n);
    start = end + 1;
  }
  return ns;
}

}  // namespace

int run_eval(const std::vector<std::string>& argv) {
  const Args args("fmloc eval", argv,
                  with_llm_url(with_encoder_options(with_ranking_options(
                      {{"map", true}, {"results", true}, {"sequence", true}, {"out-dir", true},
                       {"recall-distance", true}, {"recall-n", true}, {"compare", false}}))));
  if (print_help_if_asked(args, kHelp.c_str())) return 0;
  const bool compare = args.flag("compare");
  const std::filesystem::path sequence_dir = args.required("sequence");
  const Sequence queries = read_sequence(sequence_dir, {.require_poses = true, .require_image_files = false});
  EvalOptions options;
  if (queries.layout == SequenceLayout::VprDatasets) options = {.recall_distance_m = 25, .recall_ns = {1, 5, 10, 20}};
  options.recall_distance_m = args.number("recall-distance", options.recall_distance_m);
  if (const auto ns = args.last("recall-n")) options.recall_ns = parse_ns(*ns);
  std::filesystem::path out_dir;

  if (compare) {
    const std::vector<std::pair<std::string, EvalResult>> methods = compare_methods(args, options);
    out_dir = args.last("out-dir").value_or(".");
    nlohmann::json json = nlohmann::json::object();
    for (const auto& [name, result] : methods) json[name] = nlohmann::json::parse(to_json(result));
    std::filesystem::create_directories(out_dir);
    write_file_atomic(out_dir / "compare.json", json.dump(2) + "\n");
    fmt::print("## Mean error [m] / room detection [%] per room\n\n{}\n## All queries\n\n{}",
               comparison_markdown(methods), recall_comparison_markdown(methods));
    std::fprintf(stderr, "eval: wrote %s\n", (out_dir / "compare.json").c_str());
    return 0;
  }

  const std::filesystem::path results_file = args.required("results");
  const MapStore map = MapStore::open(args.required("map"), MapStore::Mode::ReadOnly);
  std::vector<MapFrame> references;
  for (const StoredFrame& f : map.frames()) references.push_back(f.frame);
  const EvalResult result =
      evaluate_results(references, read_results_csv(results_file), queries, results_file.string(), options);

  out_dir = args.last("out-dir").value_or(results_file.parent_path().string());
  std::filesystem::create_directories(out_dir.empty() ? "." : out_dir);
  write_file_atomic(out_dir / "eval.csv", to_csv(result));
  write_file_atomic(out_dir / "eval.json", to_json(result));
  std::fputs(to_markdown(result, "fmloc eval: " + results_file.filename().string()).c_str(), stdout);
  std::fprintf(stderr, "eval: wrote %s and %s\n", (out_dir / "eval.csv").c_str(), (out_dir / "eval.json").c_str());
  return 0;
}

}  // namespace fmloc::cli
