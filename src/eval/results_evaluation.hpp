#pragma once
// Evaluates a results file (any method's, in RESULTS.csv form) against the map's reference poses
// and the query sequence's ground truth.
#include <span>
#include <string>
#include <vector>

#include "fmloc/metrics.hpp"
#include "localize/results_file.hpp"
#include "map/map_store.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc {

// Names match frames as FrameNames says (io/frame_names.hpp): a path ending in a frame's
// name, else with its file name. Throws fmloc::Error naming results_source for a query of the
// results that is not in the query sequence or has no rows (results with pose estimates may leave
// queries out: they count as failures), a reference that is not in the map, a name that is
// ambiguous, ranks out of order, and for a reference or query without a pose.
EvalResult evaluate_results(std::span<const MapFrame> references, std::span<const ResultRow> rows,
                            const Sequence& queries, const std::string& results_source, const EvalOptions& options);

}  // namespace fmloc
