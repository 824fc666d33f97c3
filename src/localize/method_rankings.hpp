#pragma once
// Each query's ranked references under each localization method fmloc offers: FM-Loc's semantic
// match (eq. 2), the local-feature match, the paper's joint rule (section IV-D), and a CLIP global
// descriptor baseline (the cosine of the image embeddings, as AnyLoc-style retrieval does).
//
// Local and joint matching verify a candidate set per query: the union of the top local_candidates
// references by global-embedding cosine and the top local_candidates by S_sem. Local scores that
// cover every reference (a score matrix) make every reference a candidate; scores that list only
// some pairs (a file of each query's candidates) add the listed references. The candidates and their
// scores are computed once per query (joint_candidates), and ranked under any method and any
// normalization of the joint rule afterwards.
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include "descriptor/frame_description.hpp"
#include "features/local_scores.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "fmloc/results.hpp"
#include "localize/map_matcher.hpp"
#include "match/joint_rule.hpp"

namespace fmloc {

inline constexpr MatchMode kMethods[] = {MatchMode::Semantic, MatchMode::Local, MatchMode::Joint, MatchMode::ClipGlobal};

bool needs_local_scores(MatchMode method);

struct RankedReference {
  int reference;        // index into the map's frames
  double score;         // what the method ranks by: S_sem, S_pat, S_sem + Ŝ_pat or the cosine
  Similarity semantic;  // S_sem of the pair, whatever the method
};
using Ranking = std::vector<RankedReference>;  // best first; empty: the query is unknown

// From LocalizerOptions (localizer.cpp), which has the defaults.
struct RankingOptions {
  int top_n = 1;
  double min_score = kNoMinScore;  // a query whose best score is below this is unknown
  int local_candidates = 1;
};

// The candidates of each query with S_sem and S_pat (scores' query i is queries[i]);
// on_progress(done, total) after each query. Parallel over the queries.
std::vector<std::vector<JointCandidate>> joint_candidates(const MapMatcher& matcher,
                                                          std::span<const FrameDescription> queries,
                                                          std::span<const std::vector<float>> query_rooms,
                                                          const LocalScores& scores, int local_candidates,
                                                          const std::function<void(int, int)>& on_progress = {});

bool needs_netvlad(MatchMode method);  // netvlad, patchnetvlad

// The queries' rankings under netvlad (every reference by NetVLAD distance, score 1 - d^2 / 2) or
// patchnetvlad (the reranked candidates, score minus the normalized score) from each query's
// Patch-NetVLAD match (retrieved[i] is queries[i]'s).
std::vector<Ranking> netvlad_rankings(MatchMode method, const MapMatcher& matcher,
                                      std::span<const FrameDescription> queries,
                                      std::span<const std::vector<float>> query_rooms,
                                      std::span<const PatchNetVladQueryMatch> retrieved, const RankingOptions& options);

// The queries' rankings under a method. queries[i] and query_rooms[i] (its room's unit embedding,
// empty for none) are query i's; candidates[i] its joint_candidates (only local and joint need
// them). Joint: Ŝ_pat normalized as `normalization` says, after the queries before these whose
// best-match S_pat maximum is prior_local_max.
std::vector<Ranking> rank_queries(MatchMode method, const MapMatcher& matcher, std::span<const FrameDescription> queries,
                                  std::span<const std::vector<float>> query_rooms,
                                  std::span<const std::vector<JointCandidate>> candidates, const RankingOptions& options,
                                  LocalNormalization normalization = LocalNormalization::Trajectory,
                                  double prior_local_max = 0);

}  // namespace fmloc
