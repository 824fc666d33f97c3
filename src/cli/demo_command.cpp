// fmloc demo: the whole FM-Loc pipeline on the synthetic office floor, through the same commands a
// user runs on real images, with a simulated vision-language sensor in place of CLIP.
#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "cli/args.hpp"
#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/core.hpp"
#include "fmloc/landmarks.hpp"
#include "sim/synthetic.hpp"

namespace fmloc::cli {
namespace {

constexpr const char* kHelp = R"(usage: fmloc demo [--out-dir DIR]

Runs map build, localize, eval, landmarks learn, eval --compare (semantic, local-feature, joint
and CLIP-global matching, each also with the sequence filter) and report on the synthetic office
floor (a kitchen, a hallway, a conference room and an office; 200 reference and 100 query poses;
objects that stay, repeat and move) with a simulated vision-language sensor instead of CLIP.
Landmarks are learned on the first half of the queries and judged on the second, for each
landmark rule and search. It prints a summary that fits one screen; the commands' full tables go
to DIR/tables.md, the HTML report to DIR/report/index.html. The numbers are synthetic: they show
the pipeline working, not how well CLIP localizes.

options:
)";

Flags flags() {
  Flags flags;
  return flags.own("out-dir", "DIR", "where the sequences, map, results, tables and report go", "fmloc-demo");
}

// Writes what the process prints to stdout into a file while it lives (the commands' tables), so
// that the demo's own stdout stays a summary.
class StdoutTo {
 public:
  explicit StdoutTo(const std::filesystem::path& file) : saved_(::dup(STDOUT_FILENO)) {
    std::fflush(stdout);
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
    if (fd < 0 || saved_ < 0) throw Error(file.string() + ": cannot be written");
    ::dup2(fd, STDOUT_FILENO);
    ::close(fd);
  }
  ~StdoutTo() {
    std::fflush(stdout);
    ::dup2(saved_, STDOUT_FILENO);
    ::close(saved_);
  }
  StdoutTo(const StdoutTo&) = delete;
  StdoutTo& operator=(const StdoutTo&) = delete;

 private:
  int saved_;
};

// The share of the descriptors, the queries' and the references', that landmarks left without an object.
double empty_share(const LandmarkTest& t) {
  return 100.0 * (t.emptied_queries + t.emptied_references) / (t.queries + t.references);
}

void heading(const std::string& text) { fmt::print("\n## {}\n\n", text); std::fflush(stdout); }

// "mean / room detection" of a result's total row.
std::string total_cell(const EvalResult& r) {
  return fmt::format("{:.2f} / {:.0f}", r.total.mean_error_m, r.total.room_detection_pct);
}

// Every query matched to a reference drawn at random: the baseline a localizer must beat.
EvalResult random_baseline(std::span<const Frame> references, const Sequence& queries) {
  std::mt19937 random(1);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(references.size()) - 1);
  std::vector<EvalFrame> reference_frames;
  for (const Frame& f : references) reference_frames.push_back({f.pose->t, f.room.value_or("")});
  std::vector<EvalQuery> eval_queries;
  for (const Frame& f : queries.frames) eval_queries.push_back({{f.pose->t, f.room.value_or("")}, {pick(random)}});
  return evaluate(eval_queries, reference_frames);
}

// For each landmark rule and search: the held-out error with every label and with the landmarks;
// returns whether the default pipeline meets the bar of a useful landmark set, in a sentence.
std::string print_held_out_landmarks(const Map& map, const Sequence& queries) {
  fmt::print("| rule | search | landmarks | descriptors left empty [%] | all labels [m] | landmarks [m] |\n"
             "|---|---|---:|---:|---:|---:|\n");
  std::optional<LandmarkStudyResult> default_study;
  for (const LandmarkRule rule : {LandmarkRule::Intersect, LandmarkRule::Restrict})
    for (const LandmarkSearch search : {LandmarkSearch::LeaveOneOut, LandmarkSearch::Greedy}) {
      const Localizer localizer(map, {.landmark_rule = rule});
      LandmarkStudyResult study = learn_landmarks(localizer, queries, {.search = search, .holdout = 0.5});
      const LandmarkTest& t = *study.held_out;
      fmt::print("| {} | {} | {} | {:.1f} | {:.2f} | {:.2f} |\n", landmark_rule_name(rule), landmark_search_name(search),
                 study.landmarks.size(), empty_share(t), t.error_all_labels_m, t.error_landmarks_m);
      if (rule == LocalizerOptions{}.landmark_rule && search == LandmarkOptions{}.search) default_study = std::move(study);
    }
  const LandmarkTest& t = *default_study->held_out;
  const bool lower = t.error_landmarks_m <= t.error_all_labels_m;
  const bool useful = default_study->landmarks.size() >= 5 && empty_share(t) <= 10;
  const std::string verdict = fmt::format(
      "The default pipeline ({}, {}) {} the held-out mean error ({:.2f} m against {:.2f} m with every label) "
      "with {} landmarks, {:.1f}% of descriptors left empty: {}.\n",
      landmark_rule_name(default_study->rule), landmark_search_name(default_study->search),
      lower ? "does not raise" : "RAISES", t.error_landmarks_m, t.error_all_labels_m, default_study->landmarks.size(),
      empty_share(t),
      lower && useful ? "the paper's claim holds here"
                      : "the paper's claim does NOT hold here (needs at least 5 landmarks, at most 10% empty)");
  fmt::print("\n{}", verdict);
  return verdict;
}

}  // namespace


std::string demo_help() { return kHelp + flags().help(); }

int run_demo(const std::vector<std::string>& argv) {
  const Args args("fmloc demo", argv, flags().specs());
  if (print_help_if_asked(args, demo_help())) return 0;
  const std::filesystem::path dir = args.last("out-dir").value_or("fmloc-demo");
  const std::string model(kSyntheticModel);
  const SyntheticSequences world = write_synthetic_world(dir);
  std::string labels;
  for (const std::string& label : world.labels) labels += label + '\n';
  write_file_atomic(dir / "labels.txt", labels);
  const std::string map = (dir / "map.sqlite").string(), reference = (dir / "reference").string(),
                    query = (dir / "query").string(), results = (dir / "results.csv").string(),
                    landmarks = (dir / "landmarks.txt").string(),
                    landmark_results = (dir / "landmarks" / "results.csv").string();
  const std::filesystem::path tables = dir / "tables.md", report = dir / "report";
  std::filesystem::create_directories(dir / "landmarks");
  write_file_atomic(tables, "# fmloc demo: SYNTHETIC office floor, simulated sensor (not CLIP, not real images)\n");

  const Sequence queries = read_sequence(query, {.require_image_files = false});
  fmt::print("# fmloc demo: SYNTHETIC office floor, simulated sensor (not CLIP, not real images)\n\n"
             "{} reference and {} query poses; files in {}\n",
             read_sequence(world.reference, {.require_image_files = false}).frames.size(), queries.frames.size(),
             dir.string());
  std::fflush(stdout);
  run_map_build({"--model", model, "--sequence", reference, "--labels", (dir / "labels.txt").string(), "--out", map,
                 "--rebuild"});
  run_localize({"--map", map, "--sequence", query, "--out", results});
  std::string landmark_verdict;
  {
    const StdoutTo to(tables);
    heading("Localization with every label (synthetic)");
    run_eval({"--map", map, "--results", results, "--sequence", query});
    heading("Landmark learning (synthetic): the default study, learned on the first half of the queries");
    run_landmarks_learn({"--map", map, "--sequence", query, "--holdout", "0.5", "--out", landmarks});
    run_localize({"--map", map, "--sequence", query, "--landmarks", landmarks, "--out", landmark_results});
    heading("Landmarks on held-out queries (synthetic): learned on the first 50 queries, tested on the last 50");
    landmark_verdict = print_held_out_landmarks(Map::open(map), queries);
  }
  const Map opened = Map::open(map);
  const EvalResult random = random_baseline(opened.frames(), queries);
  {
    const StdoutTo to(tables);
    const auto evaluated = [&](const std::string& file) { return evaluate(opened, read_results_csv(file), queries, file, {}); };
    const std::vector<std::pair<std::string, EvalResult>> methods = {
        {"FM-Loc, all labels", evaluated(results)},
        {"FM-Loc, learned landmarks (learned on queries 1-50)", evaluated(landmark_results)},
        {"random match", random},
    };
    heading("Comparison (synthetic): mean error [m] / room detection [%]");
    std::fputs(comparison_markdown(methods).c_str(), stdout);
    heading("Semantic, local-feature, joint and CLIP-global matching (synthetic; simulated local features)");
    run_eval({"--compare", "--map", map, "--sequence", query, "--out-dir", dir.string()});
    // The query run moves 1.36 m per frame on average: the motion scale chosen on other sensor seeds.
    heading("Every mode with the sequence filter (synthetic): hmm online, hmm-smooth offline");
    run_eval({"--compare", "--map", map, "--sequence", query, "--out-dir", (dir / "filter").string(), "--filter",
              "hmm", "--filter", "hmm-smooth", "--filter-motion", "1.5"});
  }
  run_report({"--map", map, "--results", results, "--sequence", query, "--reference", reference, "--out", report.string()});

  // The summary: every mode's total, alone and filtered, against a random match.
  const Localizer localizer(opened);
  const std::vector<MethodResult> modes = compare_modes(
      localizer, queries, {.filters = {SequenceFilter::Hmm, SequenceFilter::HmmSmooth}, .filter_motion_m = 1.5});
  const auto mode = [&](const std::string& name) -> const EvalResult& {
    return std::ranges::find(modes, name, &MethodResult::first)->second;
  };
  fmt::print("\n## Every mode on all {} queries (synthetic): mean error [m] / room detection [%]\n\n"
             "| method | alone | + hmm (online) | + hmm-smooth |\n|---|---:|---:|---:|\n",
             queries.frames.size());
  for (const MatchMode m : {MatchMode::Semantic, MatchMode::Local, MatchMode::Joint, MatchMode::ClipGlobal}) {
    const std::string name(match_mode_name(m));
    fmt::print("| {}{} | {} | {} | {} |\n", name, m == MatchMode::Semantic ? " (FM-Loc)" : "", total_cell(mode(name)),
               total_cell(mode(name + "+hmm")), total_cell(mode(name + "+hmm-smooth")));
  }
  fmt::print("| random match | {} | | |\n", total_cell(random));
  const double single = mode("semantic").total.mean_error_m, online = mode("semantic+hmm").total.mean_error_m;
  fmt::print("\nThe filter (--filter hmm, motion 1.5 m per frame) lowers FM-Loc's mean error by {:.0f}%.\n",
             100 * (1 - online / single));
  fmt::print("\n## Landmarks (learned on queries 1-50, tested on 51-100)\n\n{}", landmark_verdict);
  fmt::print("\nTables per room and every landmark rule: {}\nThe report, with the trajectory plot: {}\n",
             tables.string(), (report / "index.html").string());
  return 0;
}

}  // namespace fmloc::cli
