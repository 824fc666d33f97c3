#include "eval/results_evaluation.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "fmloc/core.hpp"
#include "io/frame_names.hpp"

namespace fmloc {

namespace {

// Why a folder of VPR-methods-evaluation's preds may lack a query.
std::string missing_rows_hint(ResultsFormat format) {
  if (format != ResultsFormat::VprPreds) return "";
  return " (VPR-methods-evaluation writes preds/ only with --num_preds_to_save N, and with --save_only_wrong_preds "
         "only for the wrong queries; Recall@N needs every query)";
}

}  // namespace

EvalResult evaluate_results(std::span<const MapFrame> references, std::span<const ResultRow> rows,
                            const Sequence& queries, const std::string& results_source, const EvalOptions& options) {
  std::vector<EvalFrame> reference_frames;
  std::vector<std::string> reference_names;
  for (const MapFrame& frame : references) {
    if (!frame.pose) throw Error(fmt::format("map frame \"{}\" has no pose; evaluation needs them", frame.name));
    reference_names.push_back(frame.name);
    reference_frames.push_back({frame.pose->t, frame.true_room.value_or("")});
  }
  const FrameNames reference_index(std::move(reference_names), "reference");
  // The VPR layout's poses are positions: its identity rotations are no ground truth.
  const bool oriented = queries.layout != SequenceLayout::VprDatasets;
  std::vector<std::string> query_names;
  std::vector<EvalQuery> eval_queries;
  for (const Frame& frame : queries.frames) {
    if (!frame.pose) throw Error(fmt::format("{}: query \"{}\" has no pose; evaluation needs them", queries.dir.string(), frame.name));
    query_names.push_back(frame.name);
    eval_queries.push_back({{frame.pose->t, frame.room.value_or(""), oriented ? std::optional(frame.pose->q) : std::nullopt}, {}});
  }
  const FrameNames query_index(std::move(query_names), "query");
  // Pose estimates leave out the queries their tool failed: those count as failures.
  const bool estimates = std::ranges::any_of(rows, [](const ResultRow& row) { return row.estimate.has_value(); });
  std::vector<bool> seen(eval_queries.size(), false);
  for (const ResultRow& row : rows) {
    const std::optional<std::size_t> q = query_index.find(row.query, results_source);
    if (!q)
      throw Error(fmt::format("{}: query \"{}\" is not in the query sequence {}", results_source, row.query,
                              queries.dir.string()));
    EvalQuery& query = eval_queries[*q];
    seen[*q] = true;
    if (row.estimate) query.estimate = row.estimate;
    if (!row.reference) continue;  // unknown: refused
    if (row.rank != static_cast<int>(query.ranked_references.size()) + 1)
      throw Error(fmt::format("{}: query \"{}\" has rank {} where rank {} was due", results_source, row.query, row.rank,
                              query.ranked_references.size() + 1));
    const std::optional<std::size_t> r = reference_index.find(*row.reference, results_source);
    if (!r) throw Error(fmt::format("{}: reference \"{}\" is not a frame of the map", results_source, *row.reference));
    query.ranked_references.push_back(static_cast<int>(*r));
  }
  for (std::size_t q = 0; q < seen.size(); ++q)
    if (!seen[q] && !estimates)
      throw Error(fmt::format("{}: no row for query \"{}\" of {}{}", results_source, queries.frames[q].name,
                              queries.dir.string(), missing_rows_hint(options.results_format)));
  return evaluate(eval_queries, reference_frames, options);
}

}  // namespace fmloc
