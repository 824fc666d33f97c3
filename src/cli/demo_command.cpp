// fmloc demo: the whole FM-Loc pipeline on the synthetic office floor, through the same commands a
// user runs on real images, with a simulated vision-language sensor in place of CLIP.
#include <fmt/format.h>

#include <cstdio>
#include <random>

#include "cli/args.hpp"
#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/eval.hpp"
#include "fmloc/files.hpp"
#include "fmloc/landmarks.hpp"
#include "fmloc/synthetic.hpp"

namespace fmloc::cli {
namespace {

constexpr const char* kHelp = R"(usage: fmloc demo [--out-dir DIR]

Runs map build, localize, eval, landmarks learn and eval --compare (semantic, local-feature,
joint and CLIP-global matching, each also with the sequence filter) on the synthetic office floor
(a kitchen, a hallway, a conference room and an office; 200 reference and 100 query poses;
objects that stay, repeat and move) with a simulated vision-language sensor instead of CLIP, and
prints the tables. Landmarks are learned on the first half of the queries and judged on the
second, for each landmark rule and search. The numbers are synthetic: they show the pipeline
working, not how well CLIP localizes.

options:
  --out-dir DIR      where the sequences, map, results and tables go (default fmloc-demo)
)";

// The share of the descriptors, the queries' and the references', that landmarks left without an object.
double empty_share(const LandmarkTest& t) {
  return 100.0 * (t.emptied_queries + t.emptied_references) / (t.queries + t.references);
}

void heading(const std::string& text) { fmt::print("\n## {}\n\n", text); std::fflush(stdout); }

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

// For each landmark rule and search: the held-out error with every label and with the landmarks,
// and whether the default pipeline meets the bar of a useful landmark set.
void print_held_out_landmarks(const Map& map, const Sequence& queries) {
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
  fmt::print("\nThe default pipeline ({}, {}) {} the held-out mean error ({:.2f} m against {:.2f} m with every label) "
             "with {} landmarks, {:.1f}% of descriptors left empty: {}.\n",
             landmark_rule_name(default_study->rule), landmark_search_name(default_study->search),
             lower ? "does not raise" : "RAISES", t.error_landmarks_m, t.error_all_labels_m,
             default_study->landmarks.size(), empty_share(t),
             lower && useful ? "the paper's claim holds here"
                             : "the paper's claim does NOT hold here (needs at least 5 landmarks, at most 10% empty)");
}

}  // namespace

std::string demo_help() { return kHelp; }

int run_demo(const std::vector<std::string>& argv) {
  const Args args("fmloc demo", argv, {{"out-dir", true}, {"help", false}});
  if (print_help_if_asked(args, kHelp)) return 0;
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
  std::filesystem::create_directories(dir / "landmarks");

  fmt::print("# fmloc demo: SYNTHETIC office floor, simulated sensor (not CLIP, not real images)\n\n"
             "{} reference and {} query poses; files in {}\n",
             read_sequence(world.reference, {.require_image_files = false}).frames.size(),
             read_sequence(world.query, {.require_image_files = false}).frames.size(), dir.string());
  std::fflush(stdout);
  run_map_build({"--model", model, "--sequence", reference, "--labels", (dir / "labels.txt").string(), "--out", map,
           "--rebuild"});
  run_localize({"--map", map, "--sequence", query, "--out", results});
  heading("Localization with every label (synthetic)");
  run_eval({"--map", map, "--results", results, "--sequence", query});
  heading("Landmark learning (synthetic): the default study, learned on the first half of the queries");
  run_landmarks_learn({"--map", map, "--sequence", query, "--holdout", "0.5", "--out", landmarks});
  run_localize({"--map", map, "--sequence", query, "--landmarks", landmarks, "--out", landmark_results});
  heading("Landmarks on held-out queries (synthetic): learned on the first 50 queries, tested on the last 50");
  print_held_out_landmarks(Map::open(map), read_sequence(query, {.require_image_files = false}));

  const Map opened = Map::open(map);
  const std::vector<Frame> references = opened.frames();
  const Sequence queries = read_sequence(query, {.require_image_files = false});
  const auto evaluated = [&](const std::string& file) {
    return evaluate(opened, read_results_csv(file), queries, file, {});
  };
  const std::vector<std::pair<std::string, EvalResult>> methods = {
      {"FM-Loc, all labels", evaluated(results)},
      {"FM-Loc, learned landmarks (learned on queries 1-50)", evaluated(landmark_results)},
      {"random match", random_baseline(references, queries)},
  };
  heading("Comparison (synthetic): mean error [m] / room detection [%]");
  std::fputs(comparison_markdown(methods).c_str(), stdout);
  heading("Semantic, local-feature, joint and CLIP-global matching (synthetic; simulated local features)");
  run_eval({"--compare", "--map", map, "--sequence", query, "--out-dir", dir.string()});
  // The query run moves 1.36 m per frame on average: the motion scale chosen on other sensor seeds.
  heading("Every mode with the sequence filter (synthetic): hmm online, hmm-smooth offline");
  run_eval({"--compare", "--map", map, "--sequence", query, "--out-dir", (dir / "filter").string(), "--filter", "hmm",
            "--filter", "hmm-smooth", "--filter-motion", "1.5"});
  return 0;
}

}  // namespace fmloc::cli
