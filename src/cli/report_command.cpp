// fmloc report: a results file as one self-contained HTML page.
#include <fmt/format.h>

#include <cstdio>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "fmloc/core.hpp"
#include "fmloc/report.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  return flags.own("map", "MAP", "the map the results were computed against")
      .own("results", "FILE", "RESULTS.csv of fmloc localize, or any method's in that form")
      .own("sequence", "DIR", "the query sequence with ground-truth poses")
      .own("reference", "DIR", "the reference sequence, whose images the matched references show")
      .own("out", "DIR", "where index.html goes (written atomically)")
      .rows<ReportOptions>();
}

// Thumbnail progress is shown from this many images on.
constexpr int kProgressFrom = 50;

}  // namespace

std::string report_help() {
  return R"(usage: fmloc report --map MAP --results RESULTS.csv --sequence DIR --out DIR [--reference DIR] [options]

Writes DIR/index.html, one page that needs no other file and no network: the per-room table of
fmloc eval (mean and median error, room detection, Recall@N); a plot of the reference (red) and
query (blue) positions in the floor plane with a line from each query to its rank-1 match,
coloured by the error (green to red, legend in metres); and a gallery of every query beside its
matched reference, worst first (refused queries first), with thumbnails, room labels, top objects
and the error. The page embeds only images inside the folders passed: the query sequence's, and
the reference sequence's with --reference (a map records where its images were, and a map from
someone else may point anywhere). Any other image, and one that is not on disk (the synthetic
world has poses only), is shown as a box with its name.

options:
)" + flags().help();
}

int run_report(const std::vector<std::string>& argv) {
  const Args args("fmloc report", argv, flags().specs());
  if (print_help_if_asked(args, report_help())) return 0;
  ReportOptions options;
  apply(args, options);
  check_options(options);
  if (const auto reference = args.last("reference")) options.image_folders.push_back(*reference);
  ProgressLine line;
  options.on_thumbnail = [&](int done, int total, double seconds) {
    if (total >= kProgressFrom) line.images("report", done, total, done, seconds);
  };
  const std::filesystem::path out_dir = args.required("out"), results_file = args.required("results");
  const std::string map_file = args.required("map");
  const Sequence queries = read_sequence(args.required("sequence"), {.require_poses = true, .require_image_files = false});
  const Map map = Map::open(map_file);
  const HtmlReport report = html_report(map, read_results_csv(results_file), queries, results_file.string(), options);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw Error(out_dir.string() + ": cannot create the folder: " + ec.message());
  const std::filesystem::path page = out_dir / "index.html";
  write_file_atomic(page, report.html);
  std::fprintf(stderr, "report: %d queries (%d refused), %d in the gallery, %d thumbnails, images not found: %d; wrote %s\n",
               report.queries, report.refused, report.gallery_entries, report.thumbnails, report.missing_images,
               page.c_str());
  return 0;
}

}  // namespace fmloc::cli
