// fmloc eval: the paper's table for a results file.
#include <fmt/format.h>

#include <cstdio>

#include "cli/commands.hpp"
#include "cli/model_options.hpp"
#include "eval/report_writers.hpp"
#include "eval/results_evaluation.hpp"
#include "io/file_io.hpp"

namespace fmloc::cli {
namespace {

constexpr const char* kHelp = R"(usage: fmloc eval --map MAP --results RESULTS.csv --sequence DIR [options]

Prints, per ground-truth room of the queries and in total, the mean (and median) translation error
between each query and its rank-1 reference, the room detection rate (the matched reference's
ground-truth room is the query's), and Recall@N (a reference within the distance among the first
N), as Markdown; writes the same as eval.csv and eval.json.

options:
  --map MAP             the map the results were computed against (reference poses and rooms)
  --results FILE        RESULTS.csv of fmloc localize, or any method's in that form
  --sequence DIR        the query sequence with ground-truth poses (images are not read)
  --out-dir DIR         where eval.csv and eval.json go (default: the results file's folder)
  --recall-distance M   Recall@N distance threshold in metres (default 1, for indoor maps)
  --recall-n N,N,...    the N of Recall@N (default 1,5,10)
)";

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
                  {{"map", true}, {"results", true}, {"sequence", true}, {"out-dir", true}, {"recall-distance", true},
                   {"recall-n", true}, {"help", false}});
  if (print_help_if_asked(args, kHelp)) return 0;
  const std::filesystem::path results_file = args.required("results");
  const MapStore map = MapStore::open(args.required("map"), MapStore::Mode::ReadOnly);
  const Sequence queries = read_sequence(args.required("sequence"), {.require_poses = true, .require_image_files = false});
  EvalOptions options;
  options.recall_distance_m = args.number("recall-distance", options.recall_distance_m);
  if (const auto ns = args.last("recall-n")) options.recall_ns = parse_ns(*ns);
  std::vector<MapFrame> references;
  for (const StoredFrame& f : map.frames()) references.push_back(f.frame);
  const EvalResult result =
      evaluate_results(references, read_results_csv(results_file), queries, results_file.string(), options);

  const std::filesystem::path out_dir = args.last("out-dir").value_or(results_file.parent_path().string());
  std::filesystem::create_directories(out_dir.empty() ? "." : out_dir);
  write_file_atomic(out_dir / "eval.csv", to_csv(result));
  write_file_atomic(out_dir / "eval.json", to_json(result));
  std::fputs(to_markdown(result, "fmloc eval: " + results_file.filename().string()).c_str(), stdout);
  std::fprintf(stderr, "eval: wrote %s and %s\n", (out_dir / "eval.csv").c_str(), (out_dir / "eval.json").c_str());
  return 0;
}

}  // namespace fmloc::cli
