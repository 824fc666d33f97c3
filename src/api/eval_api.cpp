// eval.hpp: results evaluated against a map, and every matching mode compared.
#include <fmt/format.h>

#include <algorithm>

#include "api/internal.hpp"
#include "descriptor/scene_encoder.hpp"
#include "eval/results_evaluation.hpp"
#include "fmloc/evaluation.hpp"

namespace fmloc {
namespace {

std::vector<MapFrame> reference_frames(const LoadedMap& map) {
  std::vector<MapFrame> references;
  for (const StoredFrame& f : map.frames) references.push_back(f.frame);
  return references;
}

}  // namespace

EvalOptions default_eval_options(const Sequence& queries) {
  if (queries.layout == SequenceLayout::VprDatasets) return {.recall_distance_m = 25, .recall_ns = {1, 5, 10, 20}};
  return {};
}

EvalResult evaluate(const Map& map, std::span<const ResultRow> results, const Sequence& queries,
                    const std::string& results_source, const EvalOptions& options) {
  return evaluate_results(reference_frames(*MapAccess::impl(map).loaded), results, queries, results_source, options);
}

std::vector<MethodResult> compare_modes(const Localizer& localizer, const Sequence& queries,
                                        const CompareOptions& options) {
  const Localizer::Impl& l = LocalizerAccess::impl(localizer);
  const bool filtered = std::ranges::any_of(options.filters, [](SequenceFilter f) { return f != SequenceFilter::None; });
  options.check();
  // Filtering runs along the path: the queries in time order.
  std::vector<std::size_t> order(queries.frames.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  if (filtered) {
    try {
      order = time_order(queries);
    } catch (const Error& e) {
      throw Error(std::string("CompareOptions::filters: ") + e.what());
    }
  }
  std::vector<Frame> frames;
  for (const std::size_t q : order) frames.push_back(queries.frames[q]);
  const bool netvlad = MapStore::open(l.map.file(), MapStore::Mode::ReadOnly).netvlad_model().has_value();
  std::vector<MatchMode> modes = options.modes;
  if (modes.empty()) {
    modes.assign(std::begin(kMethods), std::end(kMethods));
    if (netvlad) modes.insert(modes.end(), {MatchMode::NetVlad, MatchMode::PatchNetVlad});
  }
  const bool local = std::ranges::any_of(modes, needs_local_scores);
  const bool patch = std::ranges::find(modes, MatchMode::PatchNetVlad) != modes.end();
  const Evidence evidence = l.gather(
      image_inputs(frames), 0,
      {.candidates = local,
       .local = l.options.local_source || l.options.local_scores.given() || !netvlad ? std::nullopt : std::optional(LocalSource::PatchNetVlad),
       .netvlad = patch || std::ranges::find(modes, MatchMode::NetVlad) != modes.end(),
       .rerank = patch});
  RankingOptions ranking = l.ranking;
  ranking.top_n = options.top_n.value_or(std::max(ranking.top_n, std::ranges::max(options.eval.recall_ns)));
  const LocalNormalization normalization = options.online ? LocalNormalization::Online : LocalNormalization::Trajectory;
  const std::vector<MapFrame> references = reference_frames(l.queries->map());
  std::vector<MethodResult> methods;
  const auto add = [&](const std::string& name, const std::vector<Ranking>& rankings) {
    std::vector<ResultRow> rows;
    for (std::size_t q = 0; q < rankings.size(); ++q) {
      if (rankings[q].empty()) rows.push_back({.query = frames[q].name});
      for (std::size_t rank = 0; rank < rankings[q].size(); ++rank)
        rows.push_back({.query = frames[q].name,
                        .rank = static_cast<int>(rank) + 1,
                        .reference = references[rankings[q][rank].reference].name});
    }
    methods.emplace_back(name, evaluate_results(references, rows, queries, name, options.eval));
  };
  for (const MatchMode method : modes) add(std::string(match_mode_name(method)), l.rank(method, evidence, ranking, normalization, 0));
  for (const SequenceFilter filter : options.filters) {
    if (filter == SequenceFilter::None) continue;
    const std::shared_ptr<const TransitionGraph> graph = l.transitions(localizer.filter_motion(options.filter_motion_m));
    for (const MatchMode method : modes) {
      const std::vector<Belief> posteriors =
          l.posteriors(filter, {.temperature = emission_temperature(method)}, *graph,
                        l.filter_candidates(method, evidence, normalization, 0));
      std::vector<Ranking> rankings;
      for (std::size_t q = 0; q < posteriors.size(); ++q)
        rankings.push_back(l.posterior_ranking(evidence.descriptions[q], evidence.rooms[q], posteriors[q], ranking.top_n));
      add(fmt::format("{}+{}", match_mode_name(method), sequence_filter_name(filter)), rankings);
    }
  }
  return methods;
}

}  // namespace fmloc
