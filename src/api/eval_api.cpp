// eval.hpp: results evaluated against a map, and every matching mode compared.
#include <algorithm>

#include "api/internal.hpp"
#include "descriptor/scene_encoder.hpp"
#include "eval/results_evaluation.hpp"
#include "fmloc/eval.hpp"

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
  const std::vector<ImageInput> frames = image_inputs(queries.frames);
  const Evidence evidence = l.gather(frames, 0, true);
  RankingOptions ranking = l.ranking;
  ranking.top_n = options.top_n.value_or(std::max(ranking.top_n, std::ranges::max(options.eval.recall_ns)));
  const std::vector<MapFrame> references = reference_frames(l.queries->map());
  std::vector<MethodResult> methods;
  for (const Method method : kMethods) {
    const std::vector<Ranking> rankings = l.rank(
        method, evidence, ranking, options.online ? LocalNormalization::Online : LocalNormalization::Trajectory, 0);
    std::vector<ResultRow> rows;
    for (std::size_t q = 0; q < rankings.size(); ++q) {
      if (rankings[q].empty()) rows.push_back({.query = queries.frames[q].name});
      for (std::size_t rank = 0; rank < rankings[q].size(); ++rank)
        rows.push_back({.query = queries.frames[q].name,
                        .rank = static_cast<int>(rank) + 1,
                        .reference = references[rankings[q][rank].reference].name});
    }
    const std::string name(method_name(method));
    methods.emplace_back(name, evaluate_results(references, rows, queries, name, options.eval));
  }
  return methods;
}

}  // namespace fmloc
