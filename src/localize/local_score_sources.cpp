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

std::vector<std::string> names_of(std::span<const Frame> frames) {
  std::vector<std::string> names;
  for (const Frame& f : frames) names.push_back(f.name);
  return names;
}

}  // namespace

ReferenceLocalFeatures ReferenceLocalFeatures::load(const LoadedMap& map) {
  ReferenceLocalFeatures out;
  for (const StoredFrame& f : map.frames) out.reference_names_.push_back(f.frame.name);
  if (map.settings.model_source.starts_with(kSyntheticModelPrefix)) {
    out.world_ = synthetic_world(map.settings.model_source);
    return out;
  }
  const std::string extractor = local_feature_identity(LocalFeatureOptions{});
  std::vector<std::optional<LocalFeatures>> stored =
      MapStore::open(map.file, MapStore::Mode::ReadOnly).local_features(extractor);
  const auto missing = std::ranges::count_if(stored, [](const auto& f) { return !f.has_value(); });
  if (missing > 0)
    throw Error(fmt::format("{}: {} of {} frames have no local features of {} (a map built with "
                            "--no-local-features or by an older fmloc); run fmloc map build again to add them",
                            map.file.string(), missing, stored.size(), extractor));
  auto features = std::make_shared<std::vector<LocalFeatures>>();
  for (std::optional<LocalFeatures>& f : stored) features->push_back(std::move(*f));
  out.features_ = std::move(features);
  return out;
}

std::unique_ptr<LocalScores> ReferenceLocalFeatures::scores_for(std::span<const Frame> queries,
                                                                const std::function<void(int, int)>& on_progress) const {
  if (world_) return std::make_unique<SimulatedLocalScores>(*world_, names_of(queries), reference_names_);
  const LocalFeatureOptions options;
  std::vector<LocalFeatures> query_features(queries.size());
  std::atomic<int> done = 0;
  std::mutex progress;
  parallel_for(static_cast<int>(queries.size()), [&](int i) {
    query_features[i] = extract_local_features(queries[i].image, options);
    const int finished = ++done;
    if (on_progress) {
      const std::lock_guard lock(progress);
      on_progress(finished, static_cast<int>(queries.size()));
    }
  });
  return std::make_unique<FeatureScores>(std::move(query_features), features_, options);
}

std::unique_ptr<LocalScores> open_local_scores(const LoadedMap& map, const Sequence& queries,
                                               const LocalScoreSource& source,
                                               const std::function<void(int, int)>& on_progress) {
  if (source.matrix_file) {
    std::vector<std::string> references;
    for (const StoredFrame& f : map.frames) references.push_back(f.frame.name);
    return std::make_unique<MatrixScores>(
        read_score_matrix(*source.matrix_file, names_of(queries.frames), references, {source.are_distances}));
  }
  if (source.are_distances) throw Error("--local-scores-are-distances needs --local-scores FILE");
  return ReferenceLocalFeatures::load(map).scores_for(queries.frames, on_progress);
}

}  // namespace fmloc
