// fmloc eval: the paper's table for a results file, or every matching mode compared.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <span>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/core.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  flags.own("map", "MAP", "the map the results were computed against (reference poses and rooms)")
      .own("results", "FILE",
           "RESULTS.csv of fmloc localize, or any method's predictions: a CSV with\n"
           "query and reference columns (rank optional; other columns ignored), or\n"
           "a file of the field's tools (--results-format)")
      .own("sequence", "DIR", "the query sequence with ground-truth poses (images are not read)")
      .own("out-dir", "DIR", "where eval.csv and eval.json go", "the results file's folder")
      .rows<EvalOptions>()
      .rows<SequenceOptions>({"skip_unmatched_tum_frames"})
      .own("compare", "", "localize the queries with every mode and compare them (below)");
  ranking_flags(flags).rows<CompareOptions>({"modes", "filters", "filter_motion_m"});
  return engine_flags(server_flags(flags), kMapsModelHelp, true);
}

// The queries of a RESULTS.csv of fmloc localize whose objects column is empty: with --landmarks,
// those the landmarks left without an object (without, every query has its top-k). A predictions
// file has no objects column, so it has none. Results read as fmloc are a RESULTS.csv (read_results
// checks its header), so the file is not read again.
int queries_without_objects(ResultsFormat format, std::span<const ResultRow> rows) {
  if (format != ResultsFormat::Fmloc) return 0;
  return static_cast<int>(std::ranges::count_if(rows, [](const ResultRow& r) { return r.rank == 1 && r.objects.empty(); }));
}

// The results file read in options.results_format and evaluated; then (a failure prints its error
// alone) stderr says what auto took it for and that hloc's poses were turned around.
struct EvaluatedFile {
  ResultsFormat format;
  std::vector<ResultRow> rows;
  EvalResult result;
};
EvaluatedFile evaluate_file(const Map& map, const std::filesystem::path& file, const Sequence& queries,
                            EvalOptions options) {
  ResultsFile results = read_results(file, options.results_format);
  const bool told = options.results_format == ResultsFormat::Auto;
  options.results_format = results.format;  // for evaluate's messages
  EvalResult result = evaluate(map, results.rows, queries, file.string(), options);
  const std::string name = printable(file.string());
  if (told) fmt::print(stderr, "eval: {}: read as {} (--results-format auto)\n", name, results_format_name(results.format));
  if (results.format == ResultsFormat::HlocPoses)
    fmt::print(stderr, "eval: {}: hloc's poses are camera-from-world (R, t); evaluated as camera-to-world (R^T, -R^T t)\n",
               name);
  return {results.format, std::move(results.rows), std::move(result)};
}

// A --results value of --compare: "NAME=FILE", or a file named by its path.
std::pair<std::string, std::filesystem::path> named_results(const std::string& value) {
  const std::size_t eq = value.find('=');
  if (eq == std::string::npos || eq == 0) return {value, value};
  return {value.substr(0, eq), value.substr(eq + 1)};
}

}  // namespace

std::string eval_help() {
  return R"(usage: fmloc eval --map MAP --results RESULTS.csv --sequence DIR [options]
       fmloc eval --compare --map MAP --sequence DIR [--results [NAME=]FILE ...] [options]

Prints, per ground-truth room of the queries and in total, the mean (and median) translation error
between each query and its rank-1 reference, the room detection rate (the matched reference's
ground-truth room is the query's), and Recall@N (a reference within the distance among the first
N), as Markdown; writes the same as eval.csv and eval.json. For a RESULTS.csv of localize
--landmarks it also says how many queries the landmarks left without an object. For a sequence in
the VPR-datasets layout (@utm_east@utm_north@ image names) the Recall@N defaults are
Recall@1,5,10,20 at 25 m, the standard of outdoor place recognition.

--results also reads the field's tools' files (--results-format; docs/formats.md). For 6-DoF
pose estimates (hloc's poses) it adds a table of their translation and rotation errors and the
pose recall at (0.25 m, 2 deg), (0.5 m, 5 deg) and (5 m, 10 deg); the first table, the error to
the matched reference, stays the paper's.

--compare localizes the query images itself with every method of fmloc localize --mode (semantic,
local, joint, clip-global, and netvlad and patchnetvlad on a map with NetVLAD descriptors, where
local and joint then take S_pat from Patch-NetVLAD; --compare-modes picks others; see fmloc
localize --help) and prints one table per room and one of
Recall@N with them side by side, plus a line for each --results file (NAME=FILE names it), so
other methods' predictions compare with fmloc's. Writes compare.json to --out-dir. It takes
localize's matching and model options; each --filter hmm or hmm-smooth (repeatable) adds every
mode once more, filtered along the path ("semantic+hmm", ...; the queries in time order).

options:
)" + flags().help();
}

int run_eval(const std::vector<std::string>& argv) {
  const Args args("fmloc eval", argv, flags().specs());
  if (print_help_if_asked(args, eval_help())) return 0;
  const Map map = Map::open(args.required("map"));
  const std::filesystem::path sequence_dir = args.required("sequence");
  // Read once, so that --skip-unposed lists the frames it drops once; --compare reads the images.
  const Sequence queries =
      args.flag("compare") ? read_queries(args, map, sequence_dir, true)
                           : read_sequence_as_asked(args, sequence_dir, {.require_poses = true, .require_image_files = false});
  EvalOptions options = default_eval_options(queries);
  apply(args, options);
  check_options(options);

  if (args.flag("compare")) {
    const Localizer localizer(map, localizer_options(args, "eval", &queries));
    CompareOptions compare{.eval = options};
    apply(args, compare, {"online", "modes", "filters", "filter_motion_m"});
    if (args.last("top-n")) compare.top_n = localizer.options().top_n;
    std::vector<MethodResult> methods = compare_modes(localizer, queries, compare);
    for (const std::string& value : args.all("results")) {
      const auto [name, file] = named_results(value);
      methods.emplace_back(name, evaluate_file(map, file, queries, options).result);
    }
    const std::filesystem::path out_dir = args.last("out-dir").value_or(".");
    nlohmann::json json = nlohmann::json::object();
    for (const auto& [name, result] : methods) json[name] = nlohmann::json::parse(to_json(result));
    std::filesystem::create_directories(out_dir);
    write_file_atomic(out_dir / "compare.json", json.dump(2) + "\n");
    fmt::print("## Mean error [m] / room detection [%] per room\n\n{}\n## All queries\n\n{}",
               comparison_markdown(methods), recall_comparison_markdown(methods));
    std::fprintf(stderr, "eval: wrote %s\n", (out_dir / "compare.json").c_str());
    return 0;
  }

  if (args.last("filter") || args.last("filter-motion"))
    throw Error("--filter and --filter-motion go with --compare (or fmloc localize --filter)");
  const std::filesystem::path results_file = args.required("results");
  const auto [format, rows, result] = evaluate_file(map, results_file, queries, options);
  const std::filesystem::path out_dir = args.last("out-dir").value_or(results_file.parent_path().string());
  std::filesystem::create_directories(out_dir.empty() ? "." : out_dir);
  write_file_atomic(out_dir / "eval.csv", to_csv(result));
  write_file_atomic(out_dir / "eval.json", to_json(result));
  std::fputs(to_markdown(result, "fmloc eval: " + results_file.filename().string()).c_str(), stdout);
  if (const int emptied = queries_without_objects(format, rows); emptied > 0)
    fmt::print("\n{} of {} queries had no object left by the landmarks (localize --landmark-empty decided their "
               "match).\n",
               emptied, queries.frames.size());
  std::fprintf(stderr, "eval: wrote %s and %s\n", (out_dir / "eval.csv").c_str(), (out_dir / "eval.json").c_str());
  return 0;
}

}  // namespace fmloc::cli
