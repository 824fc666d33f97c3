// fmloc localize: matches every image of a query sequence against a map and writes RESULTS.csv.
#include <fmt/format.h>

#include <cstdio>

#include "cli/commands.hpp"
#include "cli/pipeline_options.hpp"
#include "descriptor/label_list.hpp"
#include "localize/method_rankings.hpp"
#include "localize/results_file.hpp"
#include "map/map_labels.hpp"

namespace fmloc::cli {
namespace {

const std::string kHelp = std::string(R"(usage: fmloc localize --map MAP --sequence DIR --out RESULTS.csv [options]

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
  --top-n N          references per query (default 5)
  --min-score S      below this best score a query is "unknown" (default: never)
  --top-k N          objects per descriptor when matching (default: the map's)
  --theta X          room threshold θ (default: the map's; 1 turns the room term off)
  --landmarks FILE   keep only these labels of each descriptor's top-k (fmloc landmarks learn)
  --mode M           semantic (default), local, joint or clip-global
  --online           joint: normalize S_pat by the running maximum over the queries so far
  --local-candidates K  references verified per query: top K by cosine and top K by S_sem
                     (default 20)
  --local-scores FILE   S_pat from another program (Patch-NetVLAD, NetVLAD) instead of ORB: CSV
                     with a header row of reference image names and a first column of query image
                     names, or .npy of shape (queries, references) in poses.csv order; scores >= 0,
                     higher is better; every reference is then a candidate
  --local-scores-are-distances  the file holds distances d; S_pat = 1 / (1 + d)
  --llm-url URL      where the map's language-model server is now, if it moved
  --embed-url URL    where the map's embedding server is now, if it moved
  --config FILE      a TOML file of these options, keys named like the long flags
)") + kEncoderOptionsHelp;

}  // namespace

int run_localize(const std::vector<std::string>& argv) {
  const Args args("fmloc localize", argv,
                  with_llm_url(with_encoder_options(with_ranking_options(
                      {{"map", true}, {"sequence", true}, {"out", true}, {"landmarks", true}, {"mode", true}}))));
  if (print_help_if_asked(args, kHelp.c_str())) return 0;
  const std::string out_file = args.required("out");
  const Method method = parse_method(args.last("mode").value_or("semantic"), "--mode");
  MapQueries queries = open_map_for_queries(args.required("map"), args);
  MatchOptions options = match_options(queries.map.settings, args);
  if (const auto file = args.last("landmarks"))
    options.landmarks = landmark_ids(read_label_file(*file), queries.map.labels, *file);
  const MapMatcher localizer(queries.map, options, queries.room_embedder());
  const Sequence sequence = queries.read(args.required("sequence"), false);
  // Before the descriptions, so that a bad score file fails at once.
  const std::unique_ptr<LocalScores> local_scores =
      needs_local_scores(method) ? local_scores_for(queries.map, sequence, args) : nullptr;
  const std::vector<FrameDescription> descriptions = describe_with_progress(queries, sequence, "localize");
  std::vector<std::vector<float>> query_rooms;
  for (const FrameDescription& d : descriptions) query_rooms.push_back(queries.room_embedding(d));
  MethodRanker ranker(queries.map, localizer, descriptions, query_rooms, local_scores.get(),
                      ranking_options(options, args), verification_progress("localize"));
  const std::vector<Ranking> rankings = ranker.rank(method);

  const std::vector<std::string> labels = label_texts(queries.map.labels);
  std::vector<ResultRow> rows;
  int unknown = 0;
  for (std::size_t q = 0; q < descriptions.size(); ++q) {
    const FrameDescription& d = descriptions[q];
    ResultRow row{sequence.frames[q].name, 1, std::nullopt, {0, 0, 0}, d.room,
                  objects_field(localizer.query_descriptor(d).objects, labels), std::nullopt};
    if (rankings[q].empty()) {
      ++unknown;
      rows.push_back(row);
    }
    for (std::size_t rank = 0; rank < rankings[q].size(); ++rank) {
      const RankedReference& match = rankings[q][rank];
      const StoredFrame& reference = queries.map.frames[match.reference];
      row.rank = static_cast<int>(rank) + 1;
      row.reference = reference.frame.name;
      row.score = {match.score, match.semantic.object, match.semantic.room};
      row.pose = reference.frame.pose;
      rows.push_back(row);
    }
  }
  write_results_csv(out_file, rows);
  std::fprintf(stderr, "localize: %zu queries against %zu references (%s), %d unknown; wrote %s\n",
               descriptions.size(), queries.map.frames.size(), std::string(method_name(method)).c_str(), unknown,
               out_file.c_str());
  return 0;
}

}  // namespace fmloc::cli
