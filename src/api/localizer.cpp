// fmloc.hpp: localizing frames against a map, one by one, in batches and along trajectories.
#include <fmt/format.h>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "api/internal.hpp"
#include "io/log.hpp"
#include "io/text.hpp"
#include "map/map_labels.hpp"
#include "io/csv.hpp"
#include "io/names.hpp"
#include "filter/map_connections.hpp"

namespace fmloc {

std::string_view local_score_order_name(LocalScoreOrder order) {
  switch (order) {
    case LocalScoreOrder::Higher: return "higher";
    case LocalScoreOrder::Lower: return "lower";
  }
  return "?";
}

LocalScoreOrder parse_local_score_order(std::string_view name) {
  return parse_name(name, {LocalScoreOrder::Higher, LocalScoreOrder::Lower}, local_score_order_name,
                    "local score order");
}
std::string_view local_source_name(LocalSource source) {
  switch (source) {
    case LocalSource::Orb: return "orb";
    case LocalSource::PatchNetVlad: return "patchnetvlad";
    case LocalSource::File: return "file";
  }
  return "?";
}

LocalSource parse_local_source(std::string_view name) {
  return parse_name(name, {LocalSource::Orb, LocalSource::PatchNetVlad, LocalSource::File}, local_source_name,
                    "local source");
}

namespace {

// Progress of one step of a call, as the caller's callback takes it; false from it stops the call.
class StepProgress {
 public:
  StepProgress(const ProgressCallback& callback, Progress::Step step)
      : callback_(callback), step_(step), start_(std::chrono::steady_clock::now()) {}
  void operator()(int done, int total) const {
    if (!callback_) return;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (!callback_({step_, done, total, done, seconds}) && done < total)
      throw Cancelled(fmt::format("stopped after {} of {} frames", done, total));
  }

 private:
  const ProgressCallback& callback_;
  Progress::Step step_;
  std::chrono::steady_clock::time_point start_;
};

LocalSource local_source_of(const LocalizerOptions& o) {
  const bool file = o.local_scores.given();
  const LocalSource source = o.local_source.value_or(file ? LocalSource::File : LocalSource::Orb);
  if (file != (source == LocalSource::File))
    throw Error(fmt::format("LocalizerOptions::local_source: {} {}", local_source_name(source),
                            file ? "does not read LocalizerOptions::local_scores (give file, or no scores)"
                                 : "needs LocalizerOptions::local_scores"));
  return source;
}

MatchOptions match_options(const LoadedMap& map, const LocalizerOptions& o) {
  o.check();
  MatchOptions m;
  m.top_n = o.top_n;
  m.top_k = o.top_k.value_or(map.settings.top_k);
  m.theta = o.theta.value_or(map.settings.theta);
  m.min_score = o.min_score.value_or(kNoMinScore);
  if (!o.landmarks.empty()) m.landmarks = landmark_ids(o.landmarks, map.labels, "LocalizerOptions::landmarks");
  m.landmark_rule = o.landmark_rule;
  m.landmark_empty = o.landmark_empty;
  return m;
}

}  // namespace

std::filesystem::path user_answer_cache() {
  const std::filesystem::path tail = std::filesystem::path("fmloc") / "answers.sqlite";
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) {
    if (std::filesystem::path(xdg).is_absolute()) return xdg / tail;
    log_warning(fmt::format("XDG_CACHE_HOME={} is not an absolute path and is ignored (the XDG base directory "
                            "specification); the answer cache is under ~/.cache",
                            printable(xdg)));
  }
  if (const char* home = std::getenv("HOME"); home && *home) return std::filesystem::path(home) / ".cache" / tail;
  return {};
}

std::string_view sequence_filter_name(SequenceFilter filter) {
  switch (filter) {
    case SequenceFilter::None: return "none";
    case SequenceFilter::Hmm: return "hmm";
    case SequenceFilter::HmmSmooth: return "hmm-smooth";
  }
  return "?";
}

SequenceFilter parse_sequence_filter(std::string_view name) {
  return parse_name(name, {SequenceFilter::None, SequenceFilter::Hmm, SequenceFilter::HmmSmooth}, sequence_filter_name,
                    "sequence filter");
}

std::vector<ResultRow> result_rows(std::string_view query, const Localization& localization) {
  std::string objects;
  for (const DetectedObject& o : localization.objects)
    objects += fmt::format("{}{}:{}", objects.empty() ? "" : ";", o.label, o.score);
  ResultRow row{std::string(query), 1, std::nullopt, 0, 0, 0, localization.room, objects, std::nullopt};
  if (!localization.known()) return {row};
  std::vector<ResultRow> rows;
  for (std::size_t rank = 0; rank < localization.matches.size(); ++rank) {
    const ReferenceMatch& m = localization.matches[rank];
    row.rank = static_cast<int>(rank) + 1;
    row.reference = m.reference;
    row.score = m.score;
    row.s_obj = m.object_score;
    row.s_room = m.room_score;
    row.pose = m.pose;
    row.map = m.map;
    rows.push_back(row);
  }
  return rows;
}

// ---- Localizer ---------------------------------------------------------------------------------

Evidence Evidence::frame(std::size_t i) const {
  Evidence one;
  one.descriptions = {descriptions[i]};
  one.rooms = {rooms[i]};
  if (!candidates.empty()) one.candidates = {candidates[i]};
  if (!retrieved.empty()) one.retrieved = {retrieved[i]};
  return one;
}

void Evidence::append(Evidence&& more) {
  std::ranges::move(more.descriptions, std::back_inserter(descriptions));
  std::ranges::move(more.rooms, std::back_inserter(rooms));
  std::ranges::move(more.candidates, std::back_inserter(candidates));
  std::ranges::move(more.retrieved, std::back_inserter(retrieved));
}

const LocalScoreSource& Localizer::Impl::local_scores() const {
  const std::lock_guard lock(mutex_);
  if (local_scores_) return *local_scores_;
  const LoadedMap& loaded = queries->map();
  const LocalScoresOptions& given = options.local_scores;
  if (given.given())
    local_scores_ = matrix_score_source(loaded, {given.file, given.matrix, given.query_names, given.are_distances,
                                                 given.order == LocalScoreOrder::Lower, given.pairs});
  else if (auto simulated = simulated_score_source(queries->encoder(), loaded))
    local_scores_ = std::move(simulated);
  else
    local_scores_ = feature_score_source(MapAccess::impl(map).reference_features(), options.engine.max_image_pixels);
  return *local_scores_;
}

Evidence Localizer::Impl::gather_for_mode(std::span<const ImageInput> frames, int first) const {
  return gather(frames, first,
                {.candidates = needs_local_scores(method),
                 .netvlad = needs_netvlad(method),
                 .rerank = method == MatchMode::PatchNetVlad});
}

const NetVladReferences& Localizer::Impl::netvlad() const {
  const std::lock_guard lock(mutex_);
  if (!netvlad_) {
    std::vector<std::filesystem::path> files;
    for (const Map& m : maps) files.push_back(m.file());
    netvlad_ = std::make_unique<NetVladReferences>(files, options.netvlad, options.engine);
  }
  return *netvlad_;
}

int Localizer::Impl::patchnetvlad_candidates() const {
  return options.patchnetvlad_candidates.value_or(netvlad().config().candidates());
}

Evidence Localizer::Impl::gather(std::span<const ImageInput> frames, int first, const Gathered& what) const {
  const bool candidates = what.candidates, netvlad_ranking = what.netvlad, rerank = what.rerank;
  const bool patch_scores = candidates && what.local.value_or(source) == LocalSource::PatchNetVlad;
  Evidence e;
  const StepProgress describing(options.on_progress, Progress::Step::Describe);
  e.descriptions = queries->describe(frames, [&](int done, int total, double) {
    describing(done, total);
    return true;
  });
  for (const FrameDescription& d : e.descriptions) e.rooms.push_back(queries->room_embedding(d));
  // Each frame's Patch-NetVLAD features are extracted once, for its ranking and its S_pat.
  std::vector<PatchNetVladFeatures> features;
  if (netvlad_ranking || patch_scores) {
    const NetVladReferences& references = netvlad();
    const int reranked = rerank || patch_scores ? patchnetvlad_candidates() : 0;
    const StepProgress extracting(options.on_progress, Progress::Step::LocalFeatures);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      PatchNetVladFeatures f = references.extract(frames[i]);
      e.retrieved.push_back(references.match(f, reranked));
      if (patch_scores) features.push_back(std::move(f));
      extracting(static_cast<int>(i) + 1, static_cast<int>(frames.size()));
    }
  }
  if (candidates) {
    const StepProgress extracting(options.on_progress, Progress::Step::LocalFeatures);
    const std::unique_ptr<LocalScores> scores = patch_scores
                                                    ? patchnetvlad_scores(netvlad(), std::move(features), e.retrieved)
                                                    : local_scores().scores_for(frames, first, extracting);
    const StepProgress verifying(options.on_progress, Progress::Step::Verify);
    e.candidates = joint_candidates(*matcher, e.descriptions, e.rooms, *scores, options.local_candidates, verifying);
  }
  return e;
}

std::vector<Ranking> Localizer::Impl::rank(MatchMode m, const Evidence& evidence, const RankingOptions& r,
                                           LocalNormalization normalization, double prior_local_max) const {
  std::vector<Ranking> rankings =
      needs_netvlad(m) ? netvlad_rankings(m, *matcher, evidence.descriptions, evidence.rooms, evidence.retrieved, r)
                       : rank_queries(m, *matcher, evidence.descriptions, evidence.rooms, evidence.candidates, r,
                                      normalization, prior_local_max);
  for (std::size_t q = 0; q < rankings.size(); ++q)
    if (matcher->refuses(evidence.descriptions[q])) rankings[q].clear();
  return rankings;
}

Localization Localizer::Impl::localization(const FrameDescription& description, const Ranking& ranking) const {
  Localization out;
  out.room = description.room;
  const FilteredObjects objects = matcher->query_objects(description);
  for (const ObjectScore& o : objects.objects) out.objects.push_back({labels[o.label], o.score});
  out.landmarks_left_none = objects.emptied;
  for (const RankedReference& m : ranking) {
    const MapFrame& reference = queries->map().frames[m.reference].frame;
    out.matches.push_back({reference.name, reference.pose, m.score, m.semantic.object, m.semantic.room,
                           map_names.empty() ? "" : map_names[map_of(m.reference)]});
  }
  return out;
}

std::vector<Ranking> Localizer::Impl::filter_candidates(MatchMode m, const Evidence& evidence,
                                                        LocalNormalization normalization, double prior_local_max) const {
  // Every verified candidate of local and joint matching counts; a score matrix's best ones.
  const RankingOptions candidates{.top_n = std::max({ranking.top_n, kFilterCandidates, 2 * ranking.local_candidates}),
                                  .min_score = kNoMinScore,
                                  .local_candidates = ranking.local_candidates};
  return rank(m, evidence, candidates, normalization, prior_local_max);
}

std::shared_ptr<const TransitionGraph> Localizer::Impl::transitions(double motion_m) const {
  const std::lock_guard lock(mutex_);
  std::shared_ptr<const TransitionGraph>& graph = transitions_[motion_m];
  if (graph) return graph;
  // Each map's own: those it keeps for this motion scale (map build stores them), else computed;
  // several maps' joined where the connections say.
  const std::vector<StoredFrame>& frames = queries->map().frames;
  std::vector<TransitionGraph> parts;
  for (std::size_t m = 0; m < maps.size(); ++m) {
    const auto own = std::span(frames).subspan(first_reference[m], first_reference[m + 1] - first_reference[m]);
    std::optional<TransitionGraph> stored =
        stored_transitions(MapStore::open(maps[m].file(), MapStore::Mode::ReadOnly), motion_m, own.size());
    parts.push_back(stored ? std::move(*stored) : TransitionGraph::of_places(reference_places(own), motion_m));
  }
  graph = std::make_shared<const TransitionGraph>(maps.size() == 1 ? std::move(parts[0])
                                                                   : TransitionGraph::joined(parts, links));
  return graph;
}

double Localizer::Impl::motion_estimate() const {
  const std::lock_guard lock(mutex_);
  if (!motion_estimate_) motion_estimate_ = TransitionGraph::typical_motion(reference_places(queries->map().frames));
  return *motion_estimate_;
}

std::vector<Belief> Localizer::Impl::posteriors(SequenceFilter filter, const FilterParameters& parameters,
                                                const TransitionGraph& graph, std::span<const Ranking> candidates) const {
  if (filter == SequenceFilter::HmmSmooth) return smooth(graph, parameters, candidates);
  ForwardFilter forward(graph, parameters);
  std::vector<Belief> out;
  for (const Ranking& frame : candidates) out.push_back(forward.update(frame));
  return out;
}

Ranking Localizer::Impl::posterior_ranking(const FrameDescription& description, std::span<const float> room,
                                           const Belief& posterior, int top_n) const {
  const MapMatcher::PreparedQuery query = matcher->prepare(description, room);
  Ranking out;
  for (const auto& [state, probability] : posterior.most_probable(top_n))
    out.push_back({state, probability, matcher->similarity(query, state)});
  if (!out.empty() && out.front().score < ranking.min_score) out.clear();
  return out;
}

std::size_t Localizer::Impl::map_of(int reference) const {
  return std::ranges::upper_bound(first_reference, reference) - first_reference.begin() - 1;
}

std::vector<TransitionGraph::Link> Localizer::Impl::connections(const std::filesystem::path& file) const {
  if (file.empty()) return {};
  if (maps.size() < 2)
    throw Error(fmt::format("LocalizerOptions::map_connections: {} joins maps, but one map is given", file.string()));
  std::map<std::string, std::size_t> map_of_name;
  for (std::size_t m = 0; m < maps.size(); ++m) map_of_name[map_names[m]] = m;
  std::vector<std::map<std::string, int>> reference_of_name(maps.size());
  const std::vector<StoredFrame>& frames = queries->map().frames;
  for (int r = 0; r < static_cast<int>(frames.size()); ++r) reference_of_name[map_of(r)][frames[r].frame.name] = r;
  const auto reference = [&](const std::string& map, const std::string& frame, int line) {
    const Location where{file, line};
    const auto m = map_of_name.find(map);
    if (m == map_of_name.end())
      where.fail(fmt::format("no map is named {} (the maps are {})", as_quoted(map),
                             printable(fmt::format("{}", fmt::join(map_names, ", ")))));
    const auto r = reference_of_name[m->second].find(frame);
    if (r == reference_of_name[m->second].end())
      where.fail(fmt::format("{} has no reference frame {}", as_quoted(map), as_quoted(frame)));
    return r->second;
  };
  std::vector<TransitionGraph::Link> out;
  for (const MapConnection& c : read_map_connections(file))
    out.push_back({reference(c.map_a, c.frame_a, c.line), reference(c.map_b, c.frame_b, c.line)});
  return out;
}

Localizer::Localizer(const Map& map, const LocalizerOptions& options) : Localizer(std::span(&map, 1), options) {}

Localizer::Localizer(std::span<const Map> maps, const LocalizerOptions& options) : impl_(std::make_unique<Impl>(maps)) {
  Impl& l = *impl_;
  const Map& map = l.map;
  l.first_reference.push_back(0);
  for (const Map& m : maps) l.first_reference.push_back(l.first_reference.back() + static_cast<int>(m.size()));
  if (maps.size() > 1)
    for (const Map& m : maps) l.map_names.push_back(map_name(m));
  const std::shared_ptr<const LoadedMap>& loaded = MapAccess::impl(map).loaded;
  const MatchOptions match = match_options(*loaded, options);
  l.options = options;
  l.method = options.mode;
  l.source = local_source_of(options);
  l.queries = std::make_unique<MapQueries>(loaded, open_map_model(*loaded, options.model, options.engine,
                                                                   options.allow_precision_mismatch, "LocalizerOptions"),
                                           open_answer_cache(options.answer_cache),
                                           MapServers{options.llm_url, options.embedding_url, options.server_deadline_s});
  // Only the modes that rank by image embedding read the map's global index.
  const bool by_embedding = l.method == MatchMode::ClipGlobal || needs_local_scores(l.method);
  l.matcher = std::make_unique<MapMatcher>(*loaded, match, l.queries->room_embedder(),
                                           by_embedding ? global_search(*loaded, options.index) : GlobalSearch{});
  l.ranking = {.top_n = match.top_n, .min_score = match.min_score, .local_candidates = options.local_candidates};
  l.labels = label_texts(loaded->labels);
  // A score matrix that does not fit the map fails here, before any frame is described.
  if (needs_local_scores(l.method) && l.source != LocalSource::PatchNetVlad) l.local_scores();
  if (needs_local_scores(l.method) && l.source == LocalSource::PatchNetVlad) l.netvlad();
  if (needs_netvlad(l.method)) l.netvlad();  // as a map without descriptors or a moved checkpoint
  l.links = l.connections(options.map_connections);
}

Localizer::~Localizer() = default;
Localizer::Localizer(Localizer&&) noexcept = default;
Localizer& Localizer::operator=(Localizer&&) noexcept = default;

const Map& Localizer::map() const { return impl_->maps.front(); }
std::span<const Map> Localizer::maps() const { return impl_->maps; }
const LocalizerOptions& Localizer::options() const { return impl_->options; }

double Localizer::filter_motion(std::optional<double> filter_motion_m) const {
  return filter_motion_m ? *filter_motion_m : impl_->motion_estimate();
}

Localization Localizer::localize(const ImageInput& frame) const { return localize(std::span(&frame, 1)).front(); }

std::vector<Localization> Localizer::localize(std::span<const ImageInput> frames) const {
  const Impl& l = *impl_;
  const Evidence evidence = l.gather_for_mode(frames, 0);
  std::vector<Localization> out;
  for (std::size_t i = 0; i < evidence.size(); ++i) {
    // Each frame on its own: the joint rule normalizes by its own best local match.
    const Evidence one = evidence.frame(i);
    out.push_back(l.localization(one.descriptions[0], l.rank(l.method, one, l.ranking, LocalNormalization::Online, 0)[0]));
  }
  return out;
}

Matrix Localizer::scores(std::span<const ImageInput> frames) const {
  const Impl& l = *impl_;
  const Evidence evidence = l.gather_for_mode(frames, 0);
  const int references = static_cast<int>(l.map.size());
  RankingOptions every = l.ranking;
  every.top_n = references;
  every.min_score = -std::numeric_limits<double>::infinity();
  Matrix out(static_cast<int>(evidence.size()), references);
  std::ranges::fill(out.data, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t i = 0; i < evidence.size(); ++i) {
    const std::vector<Ranking> ranked = l.rank(l.method, evidence.frame(i), every, LocalNormalization::Online, 0);
    for (const RankedReference& r : ranked[0]) out.row(static_cast<int>(i))[r.reference] = static_cast<float>(r.score);
  }
  return out;
}

// ---- Trajectory --------------------------------------------------------------------------------

struct Trajectory::Impl {
  const Localizer::Impl& localizer;
  TrajectoryOptions options;
  Evidence evidence;
  double local_max = 0;  // joint: the best-match S_pat maximum of the frames so far
  std::shared_ptr<const TransitionGraph> transitions;  // when filtering
  FilterParameters parameters;                         // when filtering
  std::unique_ptr<ForwardFilter> online;               // when filtering: the belief after the frames so far
  double motion_m = 0;                                 // when filtering: the transitions' motion scale
  mutable std::mutex calls;  // calls from several threads take turns: each sees the frames of those before
};

Trajectory::Trajectory(const Localizer& localizer, const TrajectoryOptions& options)
    : impl_(new Impl{LocalizerAccess::impl(localizer), options, {}, 0, nullptr, {}, nullptr, 0}) {
  const Localizer::Impl& l = impl_->localizer;
  options.check();
  if (options.filter == SequenceFilter::None) return;
  impl_->motion_m = localizer.filter_motion(options.filter_motion_m);
  impl_->transitions = l.transitions(impl_->motion_m);
  impl_->parameters.temperature = options.filter_temperature.value_or(emission_temperature(l.method));
  impl_->online = std::make_unique<ForwardFilter>(*impl_->transitions, impl_->parameters);
}
Trajectory::~Trajectory() = default;
Trajectory::Trajectory(Trajectory&&) noexcept = default;
Trajectory& Trajectory::operator=(Trajectory&&) noexcept = default;

std::size_t Trajectory::size() const {
  const std::lock_guard lock(impl_->calls);
  return impl_->evidence.size();
}
const TrajectoryOptions& Trajectory::options() const { return impl_->options; }
double Trajectory::filter_motion() const { return impl_->motion_m; }

Localization Trajectory::localize(const ImageInput& frame) { return localize(std::span(&frame, 1)).front(); }

std::vector<Localization> Trajectory::localize(std::span<const ImageInput> frames) {
  Impl& t = *impl_;
  const std::lock_guard lock(t.calls);
  const Localizer::Impl& l = t.localizer;
  Evidence fresh = l.gather_for_mode(frames, static_cast<int>(t.evidence.size()));
  std::vector<Ranking> rankings;
  if (!t.online) {
    rankings = l.rank(l.method, fresh, l.ranking, LocalNormalization::Online, t.local_max);
  } else {
    const std::vector<Ranking> candidates = l.filter_candidates(l.method, fresh, LocalNormalization::Online, t.local_max);
    for (std::size_t i = 0; i < fresh.size(); ++i)
      rankings.push_back(l.posterior_ranking(fresh.descriptions[i], fresh.rooms[i], t.online->update(candidates[i]),
                                             l.ranking.top_n));
  }
  if (!fresh.candidates.empty()) t.local_max = best_local_max(fresh.candidates, t.local_max);
  std::vector<Localization> out;
  for (std::size_t i = 0; i < fresh.size(); ++i) out.push_back(l.localization(fresh.descriptions[i], rankings[i]));
  t.evidence.append(std::move(fresh));
  return out;
}

std::vector<Localization> Trajectory::whole() const {
  const Impl& t = *impl_;
  const std::lock_guard lock(t.calls);
  const Localizer::Impl& l = t.localizer;
  std::vector<Ranking> rankings;
  if (!t.transitions) {
    rankings = l.rank(l.method, t.evidence, l.ranking, LocalNormalization::Trajectory, 0);
  } else {
    const std::vector<Ranking> candidates = l.filter_candidates(l.method, t.evidence, LocalNormalization::Trajectory, 0);
    const std::vector<Belief> posteriors = l.posteriors(t.options.filter, t.parameters, *t.transitions, candidates);
    for (std::size_t i = 0; i < posteriors.size(); ++i)
      rankings.push_back(
          l.posterior_ranking(t.evidence.descriptions[i], t.evidence.rooms[i], posteriors[i], l.ranking.top_n));
  }
  std::vector<Localization> out;
  for (std::size_t i = 0; i < rankings.size(); ++i) out.push_back(l.localization(t.evidence.descriptions[i], rankings[i]));
  return out;
}

}  // namespace fmloc
