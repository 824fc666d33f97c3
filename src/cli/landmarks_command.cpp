// fmloc landmarks learn: the landmark study (section IV-C, Table III), leave-one-out or greedy.
#include <fmt/format.h>

#include <algorithm>
#include <numeric>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/core.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  flags.own("map", "MAP", "the map")
      .own("sequence", "DIR", "the query sequence to learn on (poses required)")
      .own("from-map", "", "learn on the map's references instead of a query sequence")
      .own("out", "FILE", "the landmark list to write")
      .own("test", "DIR", "a second query sequence (poses required) to test the landmarks on")
      .rows<SequenceOptions>({"skip_unmatched_tum_frames"})
      .rows<LandmarkOptions>()
      .rows<LocalizerOptions>({"landmark_rule", "landmark_empty", "top_k", "theta"});
  return engine_flags(server_flags(flags), kMapsModelHelp, true);
}

std::string counts(const LandmarkTest& t) {
  std::string text = fmt::format("{} of {} query and {} of {} reference descriptors left without an object",
                                 t.emptied_queries, t.queries, t.emptied_references, t.references);
  if (t.unknown > 0) text += fmt::format(", {} queries unknown", t.unknown);
  return text;
}

void print_test(const std::string& on, const LandmarkTest& t, std::size_t landmarks) {
  fmt::print("{} ({} queries): mean error {:.3f} m with every label, {:.3f} m with the {} landmarks ({:+.3f} m); {}\n",
             on, t.queries, t.error_all_labels_m, t.error_landmarks_m, landmarks,
             t.error_landmarks_m - t.error_all_labels_m, counts(t));
}

void print_leave_one_out(const LandmarkStudyResult& study) {
  std::vector<int> order(study.labels.size());
  std::iota(order.begin(), order.end(), 0);
  std::ranges::stable_sort(order, std::greater{}, [&](int l) { return study.error_without_m[l]; });
  fmt::print("| label | mean error without it [m] | change [m] | landmark |\n|---|---:|---:|:---:|\n");
  for (const int l : order)
    fmt::print("| {} | {:.3f} | {:+.3f} | {} |\n", printable(study.labels[l]), study.error_without_m[l],
               study.error_without_m[l] - study.baseline_error_m,
               std::ranges::find(study.landmarks, study.labels[l]) != study.landmarks.end() ? "yes" : "");
}

void print_greedy(const LandmarkStudyResult& study) {
  fmt::print("| step | removed | mean error [m] |\n|---:|---|---:|\n| 0 | | {:.3f} |\n", study.baseline_error_m);
  for (std::size_t s = 0; s < study.steps.size(); ++s)
    fmt::print("| {} | {} | {:.3f} |\n", s + 1, printable(study.steps[s].removed), study.steps[s].error_m);
}

}  // namespace

std::string landmarks_learn_help() {
  return R"(usage: fmloc landmarks learn --map MAP (--sequence DIR | --from-map) --out FILE [options]

Localizes posed queries against the map with sets of object labels, each set filtering every
descriptor as fmloc localize --landmarks filters it (--landmark-rule, --landmark-empty), and
writes the labels that matter to FILE, one per line after a "# landmark-rule: R" line, for
fmloc localize --landmarks. Room labels stay those chosen over the full label list.

--search leave-one-out (the paper's): localizes once with every label and once without each,
prints the change of the mean translation error per label, and keeps the labels whose removal
raises it by at least --min-gain. --search greedy: backward elimination; starting from every
label it removes, step by step, the label whose removal lowers the mean error most, until no
removal lowers it by at least --min-gain; the labels left are the landmarks.

A landmark set is judged on queries it was not learned from: --holdout F learns on the first
part of the queries and tests on the last F of them (a contiguous split, so that neighbouring
frames do not leak); --test DIR tests on another sequence. --from-map learns from the map's
references alone, for a place without a posed query run: each reference is a query against the
references farther than --exclude-radius from it.

options:
)" + flags().help();
}

int run_landmarks_learn(const std::vector<std::string>& argv) {
  const Args args("fmloc landmarks learn", argv, flags().specs());
  if (print_help_if_asked(args, landmarks_learn_help())) return 0;
  const std::string out_file = args.required("out");
  const bool from_map = args.flag("from-map");
  if (from_map == args.last("sequence").has_value())
    throw Error("give either --sequence DIR (a posed query run) or --from-map (the map's references)");
  LandmarkOptions options;
  apply(args, options);

  const Map map = Map::open(args.required("map"));
  const std::optional<Sequence> learn =
      from_map ? std::nullopt : std::optional(read_queries(args, map, args.required("sequence"), true));
  const std::optional<Sequence> test =
      args.last("test") ? std::optional(read_queries(args, map, *args.last("test"), true)) : std::nullopt;
  const Localizer localizer(map, localizer_options(args, "landmarks learn"));
  const LandmarkStudyResult study =
      from_map ? learn_landmarks_from_map(localizer, options) : learn_landmarks(localizer, *learn, options);

  const std::string source = from_map ? fmt::format("the map's references (excluding {} m around each)",
                                                    options.exclude_radius)
                                      : learn->dir.string();
  fmt::print("{} on {} ({} learning queries, {} references, {} labels; rule {}, empty descriptors: {}); mean error "
             "with every label: {:.3f} m.\nRoom labels stay those of the full label list during the study.\n\n",
             options.search == LandmarkSearch::Greedy ? "Greedy backward elimination" : "Leave-one-label-out", source,
             study.queries, study.references, study.labels.size(), landmark_rule_name(study.rule),
             landmark_empty_name(study.empty), study.baseline_error_m);
  if (options.search == LandmarkSearch::Greedy) print_greedy(study);
  else print_leave_one_out(study);
  const std::string criterion =
      options.search == LandmarkSearch::Greedy
          ? fmt::format("left when no removal lowered the error by >= {} m", options.min_gain)
          : fmt::format("removal raises the error by >= {} m", options.min_gain);
  fmt::print("\n{} landmarks ({}) written to {}\n", study.landmarks.size(), criterion, out_file);
  print_test("On the learning queries", study.learning, study.landmarks.size());
  if (study.held_out) print_test("On the held-out queries", *study.held_out, study.landmarks.size());

  write_landmark_file(out_file, {study.landmarks, study.rule},
                      {fmt::format("fmloc landmarks learn --search {} on {}: {}", landmark_search_name(options.search),
                                   source, criterion)});
  if (test) print_test("Test on " + test->dir.string(), test_landmarks(localizer, *test, study.landmarks),
                       study.landmarks.size());
  return 0;
}


}  // namespace fmloc::cli
