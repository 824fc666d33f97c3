#pragma once
// Each query's ranked references under each localization method fmloc offers: FM-Loc's semantic
// match (eq. 2), the local-feature match, the paper's joint rule (section IV-D), and a CLIP global
// descriptor baseline (the cosine of the image embeddings, as AnyLoc-style retrieval does).
//
// Local and joint matching verify a candidate set per query: the union of the top local_candidates
// references by global-embedding cosine and the top local_candidates by S_sem. Local scores that
// cover every reference (a score matrix) make every reference a candidate.
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "descriptor/frame_description.hpp"
#include "localize/local_scores.hpp"
#include "localize/map_matcher.hpp"
#include "match/joint_rule.hpp"

namespace fmloc {

enum class Method { Semantic, Local, Joint, ClipGlobal };

inline constexpr Method kMethods[] = {Method::Semantic, Method::Local, Method::Joint, Method::ClipGlobal};

// "semantic", "local", "joint", "clip-global".
std::string_view method_name(Method method);
// Throws fmloc::Error naming `flag` and the choices for any other text.
Method parse_method(std::string_view text, std::string_view flag);
bool needs_local_scores(Method method);

struct RankedReference {
  int reference;       // index into the map's frames
  double score;        // what the method ranks by: S_sem, S_pat, S_sem + Ŝ_pat or the cosine
  Similarity semantic;  // S_sem of the pair, whatever the method
};
using Ranking = std::vector<RankedReference>;  // best first; empty: the query is unknown

struct RankingOptions {
  int top_n = 5;
  double min_score = kNoMinScore;  // a query whose best score is below this is unknown
  int local_candidates = 20;
  LocalNormalization normalization = LocalNormalization::Trajectory;
  double prior_local_max = 0;  // joint: the best-match S_pat maximum of the queries before these
};

// The queries of one trajectory against a map. Candidate sets and their local scores are computed
// once, for whichever of local and joint is asked for first.
class MethodRanker {
 public:
  // queries[i] and query_rooms[i] (its room's unit embedding, empty for none) are query i's;
  // local_scores may be null when neither local nor joint is asked for. on_progress(done, total)
  // reports the verification of the candidates, query by query.
  MethodRanker(const LoadedMap& map, const MapMatcher& matcher, std::span<const FrameDescription> queries,
               std::span<const std::vector<float>> query_rooms, const LocalScores* local_scores,
               RankingOptions options, std::function<void(int, int)> on_progress = {});

  // Throws fmloc::Error for local or joint without local scores.
  std::vector<Ranking> rank(Method method);
  // The joint rule's normalizer after these queries: max_j S_pat(j, p_j), at least prior_local_max.
  double local_max();

 private:
  const std::vector<std::vector<JointCandidate>>& candidates();
  Ranking finish(Ranking ranking) const;

  const LoadedMap& map_;
  const MapMatcher& matcher_;
  std::span<const FrameDescription> queries_;
  std::span<const std::vector<float>> query_rooms_;
  const LocalScores* local_scores_;
  RankingOptions options_;
  std::function<void(int, int)> on_progress_;
  std::optional<std::vector<std::vector<JointCandidate>>> candidates_;
};

}  // namespace fmloc
