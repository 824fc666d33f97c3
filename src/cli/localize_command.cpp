// fmloc localize: matches every image of a query sequence against a map and writes RESULTS.csv.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  flags.own("map", "MAP", "the map (fmloc map build); repeated, several maps of one build ranked together")
      .own("sequence", "DIR", "the query images (poses are not needed)")
      .own("out", "FILE", "the results file (written atomically)")
      .rows<SequenceOptions>({"skip_unmatched_tum_frames"})
      .help_of("skip-unposed",
               "drop the TUM images without a ground-truth pose within 20 ms; without it they\n"
               "are localized all the same (either way listed once on stderr)");
  ranking_flags(flags).rows<TrajectoryOptions>().rows<LocalizerOptions>({"map_connections"});
  return engine_flags(server_flags(flags), kMapsModelHelp, true);
}

}  // namespace

std::string localize_help() {
  return R"(usage: fmloc localize --map MAP [--map MAP ...] --sequence DIR --out RESULTS.csv [options]

Describes every image of the query sequence with the model, labels and prompts recorded in the
map and writes, per query, its best references with their scores:
  query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw
`room` and `objects` are the query's room label and top-k objects (label:score;...), the pose is
the matched reference's: the query's position estimate. A query whose best score is below
--min-score gets one row with the reference "unknown".

--mode picks the match (score is what it ranks by; s_obj and s_room stay the semantic parts):
  semantic     FM-Loc's S_sem = S_obj + S_room (eq. 2), the default
  local        S_pat, the local-feature score: ORB keypoints of the query verified against the
               map's (ratio test, RANSAC homography; score = inliers) over a candidate set, the
               top --local-candidates references by CLIP image-embedding cosine and by S_sem
  joint        the paper's rule (section IV-D): S_pat is divided by the largest best-match S_pat
               of the whole query sequence (--online: of the queries so far); the semantic best
               match wins when its S_sem + Ŝ_pat beats the local best match's, else the local one;
               ranks 2.. are the other candidates by S_sem + Ŝ_pat
  clip-global  the cosine of the CLIP image embeddings (the global-descriptor baseline)
  netvlad      NetVLAD retrieval by the map's descriptors (map build --netvlad); score 1 - d^2/2
  patchnetvlad NetVLAD's top --patchnetvlad-candidates reranked as fmloc patchnetvlad match
               does; score minus its normalized score (higher is better)
On the synthetic world S_pat comes from its simulated local features. --local-source patchnetvlad
takes it from Patch-NetVLAD (a map built with --netvlad): I_p is its reranked top-1 and
S_pat = -sum_p w_p raw_p, its weighted score before the z-scores, for every reference compared.

--filter hmm or hmm-smooth follows the robot along its path instead of matching each frame on its
own: a hidden Markov model whose states are the map's references, with each frame's scores as
likelihoods exp(score / tau) (tau = 0.5 for S_sem, 4 for inliers, 0.5 for S_sem + S_pat-hat,
0.002 for the cosine, chosen on the synthetic floor; 0.02 for netvlad's and 0.5 for
patchnetvlad's scores, set by their spread, not calibrated; --filter-temperature sets another) and
transitions from the map's geometry (a Gaussian of sigma --filter-motion in the distance of
reference poses; auto: the median step between consecutive references of the map), cut
between rooms whose references are not within 1.5 m of each other, and a floor of 0.01 for a
robot carried elsewhere). Rank 1 is then the most probable reference, score
its posterior, --min-score applies to it. Frames go in time order (TUM by timestamp, poses.csv by
row, image folders by name); rows are written in the sequence's order.

--map repeated localizes against several maps built with the same model and settings (floors,
wings of a building): their references are ranked together, as in one map holding them all, and
each row gains a last column `map`, the matched reference's map by its file name. Maps of another
build are refused, naming what differs. The filter moves between the references of one map only,
unless --map-connections names pairs of frames where two maps join (docs/formats.md).

options:
)" + flags().help();
}

int run_localize(const std::vector<std::string>& argv) {
  const Args args("fmloc localize", argv, flags().specs());
  if (print_help_if_asked(args, localize_help())) return 0;
  const std::string out_file = args.required("out");
  TrajectoryOptions filtering;
  apply(args, filtering);
  const bool filtered = filtering.filter != SequenceFilter::None;
  if (args.flag("online") && filtering.filter == SequenceFilter::HmmSmooth)
    throw Error("--online and --filter hmm-smooth: smoothing decides every frame over the whole sequence; "
                "--filter hmm is the online filter");
  args.required("map");
  std::vector<Map> maps;
  for (const std::string& file : args.all("map")) maps.push_back(Map::open(file));
  const Map& map = maps.front();
  const Sequence sequence = read_queries(args, map, args.required("sequence"), false);
  // Filtered, the frames go in time order; the rows keep the sequence's.
  std::vector<std::size_t> order(sequence.frames.size());
  for (std::size_t q = 0; q < order.size(); ++q) order[q] = q;
  if (filtered) order = filter_order(sequence);
  std::vector<Frame> frames;
  for (const std::size_t q : order) frames.push_back(sequence.frames[q]);
  LocalizerOptions localizing = localizer_options(args, "localize", &sequence);
  apply(args, localizing, {"map_connections"});
  const Localizer localizer(maps, localizing);
  std::vector<Frame> references;
  for (const Map& m : maps) std::ranges::move(m.frames(), std::back_inserter(references));
  Trajectory trajectory(localizer, filtering);
  if (filtered) {
    const bool posed = std::ranges::all_of(references, [](const Frame& f) { return f.pose.has_value(); });
    std::fprintf(stderr, "localize: filter motion %s %s per frame (%s)\n",
                 fmt::format("{:.3g}", trajectory.filter_motion()).c_str(), posed ? "m" : "references",
                 !filtering.filter_motion_m ? (posed ? "estimated from the map" : "the map has no poses")
                 : args.last("filter-motion") ? "--filter-motion"
                                              : "the default");
  }
  const std::vector<Localization> online = trajectory.localize(image_inputs(frames));
  const std::vector<Localization> localized = args.flag("online") ? online : trajectory.whole();
  std::vector<const Localization*> results(localized.size());
  for (std::size_t q = 0; q < localized.size(); ++q) results[order[q]] = &localized[q];
  std::vector<ResultRow> rows;
  int unknown = 0, emptied = 0;
  for (std::size_t q = 0; q < results.size(); ++q) {
    unknown += !results[q]->known();
    emptied += results[q]->landmarks_left_none;
    for (ResultRow& row : result_rows(sequence.frames[q].name, *results[q])) rows.push_back(std::move(row));
  }
  write_results_csv(out_file, rows);
  const LocalizerOptions& used = localizer.options();
  std::string method(match_mode_name(used.mode));
  if (filtered) method += fmt::format("+{}", sequence_filter_name(filtering.filter));
  std::string landmarks;
  if (!used.landmarks.empty())
    landmarks = fmt::format(", {} landmarks ({}) left {} queries without an object ({})", used.landmarks.size(),
                            landmark_rule_name(used.landmark_rule), emptied, landmark_empty_name(used.landmark_empty));
  const std::string of_maps = maps.size() > 1 ? fmt::format(" of {} maps", maps.size()) : "";
  std::fprintf(stderr, "localize: %zu queries against %zu references%s (%s), %d unknown%s; wrote %s\n", results.size(),
               references.size(), of_maps.c_str(), method.c_str(), unknown, landmarks.c_str(), out_file.c_str());
  return 0;
}

}  // namespace fmloc::cli
