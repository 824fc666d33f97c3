// fmloc landmarks learn: the paper's leave-one-label-out study (section IV-C, Table III).
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <numeric>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/files.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::cli {
namespace {

std::string help() {
  return std::string(R"(usage: fmloc landmarks learn --map MAP --sequence DIR --out FILE [--test DIR] [options]

Localizes the query sequence against the map once with every object label and once without each
label (the softmax renormalised over the rest, so the next label moves up), and prints the change
of the mean translation error per label. Labels whose removal raises it by at least --min-gain are
written to FILE, one per line, for fmloc localize --landmarks. Room labels stay those chosen over
the full label list during the study. With --test DIR the landmarks are also tried on another
query sequence, to see whether they generalize.

options:
  --map MAP          the map
  --sequence DIR     the query sequence to learn on (poses required)
  --out FILE         the landmark list to write
  --test DIR         a second query sequence (poses required) to test the landmarks on
)") + fmt::format("  --min-gain M       the error increase in metres that makes a landmark (default {})\n",
                   LandmarkOptions{}.min_gain) +
         match_help() + server_help() + engine_help("where the map's model is now, if it moved (the same model)");
}

int run_learn(const std::vector<std::string>& argv) {
  const Args args("fmloc landmarks learn", argv,
                  with_server_options(with_engine_options(with_match_options(
                      {{"map", true}, {"sequence", true}, {"out", true}, {"test", true}, {"min-gain", true}}))));
  if (print_help_if_asked(args, help())) return 0;
  const std::string out_file = args.required("out");
  const LandmarkOptions options{.min_gain = args.number("min-gain", LandmarkOptions{}.min_gain)};
  const Map map = Map::open(args.required("map"));
  const Sequence learn = read_queries(map, args.required("sequence"), true);
  const std::optional<Sequence> test =
      args.last("test") ? std::optional(read_queries(map, *args.last("test"), true)) : std::nullopt;
  const Localizer localizer(map, localizer_options(args, "landmarks learn"));
  const LandmarkStudyResult study = learn_landmarks(localizer, learn, options);

  std::vector<int> order(study.labels.size());
  std::iota(order.begin(), order.end(), 0);
  std::ranges::stable_sort(order, std::greater{}, [&](int l) { return study.error_without_m[l]; });
  fmt::print("Leave-one-label-out on {} ({} queries, {} references, {} labels); mean error with every label: {:.3f} m.\n"
             "Room labels stay those of the full label list during the study.\n\n"
             "| label | mean error without it [m] | change [m] | landmark |\n|---|---:|---:|:---:|\n",
             learn.dir.string(), study.queries, study.references, study.labels.size(), study.baseline_error_m);
  for (const int l : order)
    fmt::print("| {} | {:.3f} | {:+.3f} | {} |\n", study.labels[l], study.error_without_m[l],
               study.error_without_m[l] - study.baseline_error_m,
               std::ranges::find(study.landmarks, study.labels[l]) != study.landmarks.end() ? "yes" : "");
  fmt::print("\n{} landmarks (removal raises the error by >= {} m) written to {}\n", study.landmarks.size(),
             options.min_gain, out_file);

  std::string file = fmt::format("# fmloc landmarks learn: labels whose removal raised the mean error on {} by >= {} m\n",
                                 learn.dir.string(), options.min_gain);
  for (const std::string& landmark : study.landmarks) file += landmark + '\n';
  write_file_atomic(out_file, file);

  if (test) {
    const LandmarkTest t = test_landmarks(localizer, *test, study.landmarks);
    fmt::print("Test on {} ({} queries): mean error {:.3f} m with every label, {:.3f} m with the {} landmarks ({:+.3f} m)\n",
               test->dir.string(), t.queries, t.error_all_labels_m, t.error_landmarks_m, study.landmarks.size(),
               t.error_landmarks_m - t.error_all_labels_m);
  }
  return 0;
}

}  // namespace

int run_landmarks(const std::vector<std::string>& args) {
  if (args.empty() || args[0] != "learn") {
    if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
      std::fputs(help().c_str(), stdout);
      return 0;
    }
    throw Error("expected the subcommand learn (fmloc landmarks learn --help)");
  }
  return run_learn({args.begin() + 1, args.end()});
}

}  // namespace fmloc::cli
