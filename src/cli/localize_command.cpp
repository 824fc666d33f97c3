// fmloc localize: matches every image of a query sequence against a map and writes RESULTS.csv.
#include <fmt/format.h>

#include <cstdio>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"

namespace fmloc::cli {
namespace {

std::string help() {
  return std::string(R"(usage: fmloc localize --map MAP --sequence DIR --out RESULTS.csv [options]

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
On the synthetic world S_pat comes from its simulated local features.

options:
  --map MAP          the map (fmloc map build)
  --sequence DIR     the query images (poses are not needed)
  --out FILE         the results file (written atomically)
)") + ranking_help() + server_help() + engine_help("where the map's model is now, if it moved (the same model)");
}

}  // namespace

int run_localize(const std::vector<std::string>& argv) {
  const Args args("fmloc localize", argv,
                  with_server_options(with_engine_options(with_ranking_options({{"map", true}, {"sequence", true}, {"out", true}}))));
  if (print_help_if_asked(args, help())) return 0;
  const std::string out_file = args.required("out");
  const Map map = Map::open(args.required("map"));
  const Sequence sequence = read_queries(map, args.required("sequence"), false);
  const Localizer localizer(map, localizer_options(args, "localize", &sequence));
  Trajectory trajectory(localizer);
  const std::vector<Localization> online = trajectory.localize(image_inputs(sequence.frames));
  const std::vector<Localization> results = args.flag("online") ? online : trajectory.whole();
  std::vector<ResultRow> rows;
  int unknown = 0, emptied = 0;
  for (std::size_t q = 0; q < results.size(); ++q) {
    unknown += !results[q].known();
    emptied += results[q].landmarks_left_none;
    for (ResultRow& row : result_rows(sequence.frames[q].name, results[q])) rows.push_back(std::move(row));
  }
  write_results_csv(out_file, rows);
  const LocalizerOptions& used = localizer.options();
  std::string landmarks;
  if (!used.landmarks.empty())
    landmarks = fmt::format(", {} landmarks ({}) left {} queries without an object ({})", used.landmarks.size(),
                            landmark_rule_name(used.landmark_rule), emptied, landmark_empty_name(used.landmark_empty));
  std::fprintf(stderr, "localize: %zu queries against %zu references (%s), %d unknown%s; wrote %s\n", results.size(),
               map.size(), std::string(match_mode_name(used.mode)).c_str(), unknown, landmarks.c_str(),
               out_file.c_str());
  return 0;
}

}  // namespace fmloc::cli
