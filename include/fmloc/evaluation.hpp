#pragma once
// Evaluating localization results against a map and a query sequence with ground truth, the way
// the paper does (fmloc eval), and comparing fmloc's matching modes side by side (fmloc eval
// --compare).
//
//   const fmloc::Sequence queries = fmloc::read_sequence("office/query", {.require_poses = true});
//   const fmloc::EvalResult r = fmloc::evaluate(map, fmloc::read_results("results.csv").rows, queries);
//   std::cout << fmloc::to_markdown(r, "office");
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fmloc/metrics.hpp"
#include "fmloc/export.hpp"
#include "fmloc/fmloc.hpp"

namespace fmloc {

// Recall@1/5/10 at 1 m for indoor maps; for a sequence in the VPR-datasets layout Recall@1/5/10/20
// at 25 m, the standard of outdoor place recognition.
FMLOC_API EvalOptions default_eval_options(const Sequence& queries);

// A name matches the frame whose name (its path relative to its sequence folder) its last
// components are, else the frame with its file name. Throws fmloc::Error naming results_source for a query of the
// results that is not in the query sequence or has no rows (results with pose estimates may leave
// queries out: they count as failures), a reference that is not in the map, a name that is
// ambiguous, ranks out of order, and for a reference or query without a pose.
FMLOC_API EvalResult evaluate(const Map& map, std::span<const ResultRow> results, const Sequence& queries,
                    const std::string& results_source = "results", const EvalOptions& options = {});

// One evaluated method of a comparison.
using MethodResult = std::pair<std::string, EvalResult>;

struct FMLOC_API CompareOptions {
  EvalOptions eval;
  bool online = false;       // joint: normalize S_pat by the running maximum instead of the whole trajectory's
  std::optional<int> top_n;  // matches kept per query; default: the localizer's, at least the largest N of Recall@N
  // Each filter other than None adds every mode once more, filtered (named "semantic+hmm", ...);
  // the queries are then localized in time order (time_order).
  std::vector<SequenceFilter> filters;
  std::optional<double> filter_motion_m = TrajectoryOptions{}.filter_motion_m;  // unset: the map's step
  // The modes compared, in this order; empty: semantic, local, joint, clip-global, and netvlad and
  // patchnetvlad when the map has NetVLAD descriptors (map build --netvlad).
  std::vector<MatchMode> modes;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

// Localizes the queries once and evaluates the modes on them, in that order (named by
// match_mode_name), then each filter's modes, with the localizer's options (its mode aside).
// Local and joint need local scores: the map's local features or LocalizerOptions::local_scores;
// on a map with NetVLAD descriptors they take Patch-NetVLAD's unless LocalizerOptions::local_source
// says otherwise (the paper's joint rule).
FMLOC_API std::vector<MethodResult> compare_modes(const Localizer& localizer, const Sequence& queries,
                                        const CompareOptions& options = {});

}  // namespace fmloc
