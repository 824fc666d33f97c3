// The public API (include/fmloc/fmloc.hpp) over the map, describer and localizer.
#include "fmloc/fmloc.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <mutex>

#include "descriptor/scene_encoders.hpp"
#include "localize/map_queries.hpp"
#include "map/map_builder.hpp"
#include "map/map_labels.hpp"
#include "localize/local_score_sources.hpp"
#include "localize/map_matcher.hpp"
#include "localize/method_rankings.hpp"

namespace fmloc {

void build_map(const std::filesystem::path& sequence_dir, const std::filesystem::path& map_file,
               const MapBuildOptions& options) {
  MapBuildRequest request;
  request.map_file = map_file;
  request.settings = default_map_settings(options.model);
  request.settings.prompt_template = options.prompt;
  request.settings.top_k = options.top_k;
  request.settings.theta = options.theta;
  set_vocabulary_proposer(request.settings, request.settings.room_vocabulary, options.room_candidates);
  request.labels = options.labels.empty() ? default_object_labels() : options.labels;
  request.rebuild = options.rebuild;
  std::unique_ptr<SceneEncoder> encoder =
      open_scene_encoder(options.model, {.threads = options.threads, .batch_size = options.batch_size});
  request.sequence = read_sequence(sequence_dir, {.require_image_files = encoder->reads_image_files()});
  fmloc::build_map(request, *encoder, [&](const MapBuildProgress& p) {
    if (options.on_progress) options.on_progress(p.done, p.total);
  });
}

struct Map::Impl {
  LoadedMap map;
};

Map::Map(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}

Map Map::open(const std::filesystem::path& file) {
  return Map(std::make_shared<const Impl>(Impl{LoadedMap::load(file)}));
}

std::size_t Map::size() const { return impl_->map.frames.size(); }
std::string Map::model() const { return impl_->map.settings.model_source; }
std::vector<std::string> Map::labels() const { return label_texts(impl_->map.labels); }

struct Localizer::Impl {
  MapQueries queries;
  MapMatcher matcher;
  Method method;
  RankingOptions ranking;
  std::optional<ReferenceLocalFeatures> local_features;  // Local and Joint only
  std::mutex describe_mutex;  // one description at a time: the describer learns room embeddings
  std::mutex local_max_mutex;
  double local_max = 0;       // Joint: the normalizer over the images localized so far
};

namespace {

Method method_of(MatchMode mode) {
  switch (mode) {
    case MatchMode::Semantic: return Method::Semantic;
    case MatchMode::Local: return Method::Local;
    case MatchMode::Joint: return Method::Joint;
    case MatchMode::ClipGlobal: return Method::ClipGlobal;
  }
  throw Error("LocalizerOptions: unknown mode");
}

MatchOptions match_options(const LoadedMap& map, const LocalizerOptions& options) {
  MatchOptions o;
  o.top_n = options.top_n;
  o.top_k = options.top_k.value_or(map.settings.top_k);
  o.theta = options.theta.value_or(map.settings.theta);
  o.min_score = options.min_score.value_or(kNoMinScore);
  if (!options.landmarks.empty()) o.landmarks = landmark_ids(options.landmarks, map.labels, "landmarks");
  return o;
}

}  // namespace

Localizer::Localizer(const Map& map, const LocalizerOptions& options) {
  if (options.local_candidates < 1)
    throw Error(fmt::format("LocalizerOptions: local_candidates must be positive, not {}", options.local_candidates));
  MapQueries queries = MapQueries::open(map.impl_->map, options.model, {.threads = options.threads});
  const MatchOptions match = match_options(queries.map, options);
  MapMatcher matcher(queries.map, match, queries.room_embedder());
  const Method method = method_of(options.mode);
  const RankingOptions ranking{.top_n = match.top_n,
                               .min_score = match.min_score,
                               .local_candidates = options.local_candidates,
                               .normalization = LocalNormalization::Online};
  std::optional<ReferenceLocalFeatures> local_features;
  if (needs_local_scores(method)) local_features = ReferenceLocalFeatures::load(queries.map);
  impl_ = std::unique_ptr<Impl>(
      new Impl{std::move(queries), std::move(matcher), method, ranking, std::move(local_features), {}, {}, 0});
}

Localizer::~Localizer() = default;
Localizer::Localizer(Localizer&&) noexcept = default;
Localizer& Localizer::operator=(Localizer&&) noexcept = default;

Localization Localizer::localize(const std::filesystem::path& image) const {
  const Frame frame{image.filename().string(), image, std::nullopt, std::nullopt};
  FrameDescription description;
  std::vector<float> room_embedding;
  {
    const std::lock_guard lock(impl_->describe_mutex);
    description = std::move(impl_->queries.describe(std::span(&frame, 1)).front());
    room_embedding = impl_->queries.room_embedding(description);
  }
  Localization out;
  out.room = description.room;
  const std::vector<std::string> labels = label_texts(impl_->queries.map.labels);
  for (const ObjectScore& o : impl_->matcher.query_descriptor(description).objects)
    out.objects.push_back({labels[o.label], o.score});
  std::unique_ptr<LocalScores> local_scores;
  RankingOptions ranking = impl_->ranking;
  if (impl_->local_features) {
    local_scores = impl_->local_features->scores_for(std::span(&frame, 1));
    const std::lock_guard lock(impl_->local_max_mutex);
    ranking.prior_local_max = impl_->local_max;
  }
  MethodRanker ranker(impl_->queries.map, impl_->matcher, std::span(&description, 1), std::span(&room_embedding, 1),
                      local_scores.get(), ranking);
  const std::vector<Ranking> rankings = ranker.rank(impl_->method);
  for (const RankedReference& m : rankings.front()) {
    const MapFrame& reference = impl_->queries.map.frames[m.reference].frame;
    out.matches.push_back({reference.name, reference.pose, m.score, m.semantic.object, m.semantic.room});
  }
  if (impl_->method == Method::Joint) {
    const double seen = ranker.local_max();
    const std::lock_guard lock(impl_->local_max_mutex);
    impl_->local_max = std::max(impl_->local_max, seen);
  }
  return out;
}

}  // namespace fmloc
