#pragma once
// Where a localization takes S_pat from: a score matrix the user names, the simulator for a map of
// the synthetic world, or else the map's stored local features verified against the query images'.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "localize/local_scores.hpp"
#include "localize/map_matcher.hpp"
#include "sequence/sequence.hpp"
#include "sim/synthetic_world.hpp"

namespace fmloc {

// The reference side of S_pat, loaded once for any number of queries: the map's local features,
// or for a map of the synthetic world its simulated ones.
class ReferenceLocalFeatures {
 public:
  // Throws fmloc::Error naming the map when it lacks local features for some frame (built with
  // --no-local-features, or by an fmloc before format version 2).
  static ReferenceLocalFeatures load(const LoadedMap& map);

  // S_pat of these query frames against the references; query features are extracted here from
  // the images, on_progress(done, total) after each.
  std::unique_ptr<LocalScores> scores_for(std::span<const Frame> queries,
                                          const std::function<void(int, int)>& on_progress = {}) const;

 private:
  std::shared_ptr<const std::vector<LocalFeatures>> features_;  // null for the synthetic world
  std::optional<SyntheticWorld> world_;
  std::vector<std::string> reference_names_;
};

struct LocalScoreSource {
  std::optional<std::filesystem::path> matrix_file;  // --local-scores
  bool are_distances = false;                        // --local-scores-are-distances
};

// The matrix when the source names one (errors name the file), else the map's local features.
std::unique_ptr<LocalScores> open_local_scores(const LoadedMap& map, const Sequence& queries,
                                               const LocalScoreSource& source,
                                               const std::function<void(int, int)>& on_progress = {});

}  // namespace fmloc
