#include "localize/local_score_sources.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>

#include "fmloc/error.hpp"
#include "io/parallel.hpp"
#include "map/map_store.hpp"
#include "sim/simulated_local_scores.hpp"
#include "sim/simulated_scene_encoder.hpp"

namespace fmloc {
namespace {

std::vector<std::string> query_names(const Sequence& queries) {
  std::vector<std::string> names;
  for (const Frame& f : queries.frames) names.push_back(f.name);
  return names;
}

std::vector<std::string> reference_names(const LoadedMap& map) {
  std::vector<std::string> names;
  for (const StoredFrame& f : map.frames) names.push_back(f.frame.name);
  return names;
}

std::vector<LocalFeatures> map_features(const LoadedMap& map, const std::string& extractor) {
  std::vector<std::optional<LocalFeatures>> stored =
      MapStore::open(map.file, MapStore::Mode::ReadOnly).local_features(extractor);
  const auto missing = std::ranges::count_if(stored, [](const auto& f) { return !f.has_value(); });
  if (missing > 0)
    throw Error(fmt::format("{}: {} of {} frames have no local features of {} (a map built with "
                            "--no-local-features or by an older fmloc); run fmloc map build again to add them",
                            map.file.string(), missing, stored.size(), extractor));
  std::vector<LocalFeatures> features;
  for (std::optional<LocalFeatures>& f : stored) features.push_back(std::move(*f));
  return features;
}

}  // namespace

std::unique_ptr<LocalScores> open_local_scores(const LoadedMap& map, const Sequence& queries,
                                               const LocalScoreSource& source,
                                               const std::function<void(int, int)>& on_progress) {
  if (source.matrix_file)
    return std::make_unique<MatrixScores>(read_score_matrix(*source.matrix_file, query_names(queries),
                                                            reference_names(map), {source.are_distances}));
  if (source.are_distances) throw Error("--local-scores-are-distances needs --local-scores FILE");
  if (map.settings.model_source.starts_with(kSyntheticModelPrefix)) {
    return std::make_unique<SimulatedLocalScores>(synthetic_world(map.settings.model_source), query_names(queries),
                                                  reference_names(map));
  }
  const LocalFeatureOptions options;
  std::vector<LocalFeatures> references = map_features(map, local_feature_identity(options));
  std::vector<LocalFeatures> query_features(queries.frames.size());
  std::atomic<int> done = 0;
  std::mutex progress;
  parallel_for(static_cast<int>(query_features.size()), [&](int i) {
    query_features[i] = extract_local_features(queries.frames[i].image, options);
    const int finished = ++done;
    if (on_progress) {
      const std::lock_guard lock(progress);
      on_progress(finished, static_cast<int>(query_features.size()));
    }
  });
  return std::make_unique<FeatureScores>(std::move(query_features), std::move(references), options);
}

}  // namespace fmloc
