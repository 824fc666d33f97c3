#include "eval/results_evaluation.hpp"

#include <fmt/format.h>

#include <map>

#include "fmloc/error.hpp"

namespace fmloc {

EvalResult evaluate_results(std::span<const MapFrame> references, std::span<const ResultRow> rows,
                            const Sequence& queries, const std::string& results_source, const EvalOptions& options) {
  std::vector<EvalFrame> reference_frames;
  std::map<std::string, int> reference_index;
  for (const MapFrame& frame : references) {
    if (!frame.pose) throw Error(fmt::format("map frame \"{}\" has no pose; evaluation needs them", frame.name));
    reference_index.emplace(frame.name, static_cast<int>(reference_frames.size()));
    reference_frames.push_back({frame.pose->t, frame.true_room.value_or("")});
  }
  std::map<std::string, int> query_index;
  std::vector<EvalQuery> eval_queries;
  for (const Frame& frame : queries.frames) {
    if (!frame.pose) throw Error(fmt::format("{}: query \"{}\" has no pose; evaluation needs them", queries.dir.string(), frame.name));
    query_index.emplace(frame.name, static_cast<int>(eval_queries.size()));
    eval_queries.push_back({{frame.pose->t, frame.room.value_or("")}, {}});
  }
  std::vector<bool> seen(eval_queries.size(), false);
  for (const ResultRow& row : rows) {
    const auto q = query_index.find(row.query);
    if (q == query_index.end())
      throw Error(fmt::format("{}: query \"{}\" is not in the query sequence {}", results_source, row.query,
                              queries.dir.string()));
    EvalQuery& query = eval_queries[q->second];
    seen[q->second] = true;
    if (!row.reference) continue;  // unknown: refused
    if (row.rank != static_cast<int>(query.ranked_references.size()) + 1)
      throw Error(fmt::format("{}: query \"{}\" has rank {} where rank {} was due", results_source, row.query, row.rank,
                              query.ranked_references.size() + 1));
    const auto r = reference_index.find(*row.reference);
    if (r == reference_index.end())
      throw Error(fmt::format("{}: reference \"{}\" is not a frame of the map", results_source, *row.reference));
    query.ranked_references.push_back(r->second);
  }
  for (std::size_t q = 0; q < seen.size(); ++q)
    if (!seen[q])
      throw Error(fmt::format("{}: no row for query \"{}\" of {}", results_source, queries.frames[q].name,
                              queries.dir.string()));
  return evaluate(eval_queries, reference_frames, options);
}

}  // namespace fmloc
