#pragma once
// The paper's fusion of the semantic score with a local-feature score (section IV-D). For query i,
// I_s is its semantic best match and I_p its local-feature best match. Every local score is divided
// by the highest best-match local score over the queries of the trajectory,
//   Ŝ_pat(i, r) = S_pat(i, r) / max_j S_pat(j, p_j),
// and the query takes I_s when S_sem(i, s) + Ŝ_pat(i, s) > S_sem(i, p) + Ŝ_pat(i, p), else I_p.
// A robot localizing online has no whole trajectory: there the maximum runs over the queries seen
// so far (j <= i).
#include <span>
#include <vector>

namespace fmloc {

// A reference a query is compared with, and its two scores.
struct JointCandidate {
  int reference;
  double semantic;  // S_sem(i, r), eq. 2
  double local;     // S_pat(i, r) >= 0, higher is better
  // False for a pair that scores listing only candidates leave out: local is 0, and the pair is no
  // candidate of the local best match (local_best, local_rankings) while the joint rule ranks it.
  bool scored = true;
  // True for the local best match the local-score source chose itself, whatever the scores:
  // Patch-NetVLAD's reranked top-1, which it ranks by z-scores among its candidates, not by S_pat.
  bool local_choice = false;
};

enum class LocalNormalization {
  Trajectory,  // by the maximum over every query of the trajectory (the paper)
  Online,      // by the running maximum over the queries so far
};

// A candidate as it ranks under a rule, with the score it ranks by.
struct RankedCandidate {
  JointCandidate candidate;
  double score;
};

// The best candidate by semantic score; ties go to the higher local score, then the lower
// reference. Candidates must not be empty.
const JointCandidate& semantic_best(std::span<const JointCandidate> candidates);
// The best candidate by local score; ties go to the higher semantic score, then the lower reference;
// a scored candidate comes before every unscored one, and the source's local_choice before all.
const JointCandidate& local_best(std::span<const JointCandidate> candidates);

// Each query's scored candidates ranked by local score (the order of local_best), score = S_pat.
std::vector<std::vector<RankedCandidate>> local_rankings(std::span<const std::vector<JointCandidate>> queries);

// Each query's candidates under the joint rule: first the one the rule chooses, then the others by
// S_sem + Ŝ_pat (ties as semantic_best), score = S_sem + Ŝ_pat. A query without candidates gets an
// empty ranking and does not count towards the maximum; a maximum of 0 makes every Ŝ_pat 0.
// prior_max is the maximum over the queries before these, for a trajectory localized piece by
// piece (one image at a time, online).
std::vector<std::vector<RankedCandidate>> joint_rankings(std::span<const std::vector<JointCandidate>> queries,
                                                         LocalNormalization normalization, double prior_max = 0);

// max_j S_pat(j, p_j) over the queries with candidates, at least prior_max.
double best_local_max(std::span<const std::vector<JointCandidate>> queries, double prior_max = 0);

}  // namespace fmloc
