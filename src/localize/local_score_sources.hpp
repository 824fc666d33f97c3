#pragma once
// Where a localization takes S_pat from: a score matrix the user names, the simulator for a map of
// the synthetic world, or else the map's stored local features verified against the query images'.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>

#include "localize/local_scores.hpp"
#include "localize/map_matcher.hpp"
#include "sequence/sequence.hpp"

namespace fmloc {

struct LocalScoreSource {
  std::optional<std::filesystem::path> matrix_file;  // --local-scores
  bool are_distances = false;                        // --local-scores-are-distances
};

// Throws fmloc::Error naming the file for a bad matrix, and naming the map when it lacks local
// features for some frame (built with --no-local-features, or by an fmloc before 0.2). Query
// features are extracted here, on_progress(done, total) after each image.
std::unique_ptr<LocalScores> open_local_scores(const LoadedMap& map, const Sequence& queries,
                                               const LocalScoreSource& source,
                                               const std::function<void(int, int)>& on_progress = {});

}  // namespace fmloc
