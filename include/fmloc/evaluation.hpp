#pragma once
// The localization metrics of the paper's section IV (Tables I-II), per ground-truth room of the
// query and over the whole query trajectory: the translation error between a query's true position
// and the position of its rank-1 reference, the room detection rate, and Recall@N at a distance.
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fmloc/export.hpp"

namespace fmloc {

// A posed image with its annotated room ("" = not annotated).
struct FMLOC_API EvalFrame {
  std::array<double, 3> position;  // metres
  std::string room;
};

struct FMLOC_API EvalQuery {
  EvalFrame truth;
  std::vector<int> ranked_references;  // indices into the references, best first; empty = refused
};

struct FMLOC_API EvalOptions {
  double recall_distance_m = 1.0;         // a reference this close (or closer) is a hit
  std::vector<int> recall_ns = {1, 5, 10};
};

// One line of the tables. Undefined values (no query to average over) are NaN.
struct FMLOC_API RoomRow {
  std::string room;
  int queries = 0;
  int localized = 0;   // queries with a non-empty ranking
  int unlabelled = 0;  // queries without a ground-truth room; they are left out of the detection rate
  double mean_error_m = 0, median_error_m = 0;  // over the localized queries
  // Share of the labelled queries whose rank-1 reference lies in their room; a refused query is
  // wrong, as the paper counts it for every method.
  double room_detection_pct = 0;
  // Per options.recall_ns: share of the queries with one of their first N references within
  // options.recall_distance_m; a refused query is a miss.
  std::vector<double> recall_pct;
};

struct FMLOC_API EvalResult {
  std::vector<RoomRow> rooms;  // one per ground-truth room of the queries, sorted by name
  RoomRow total;               // all queries, the unlabelled ones included; room = "total"
  EvalOptions options;
};

// Throws fmloc::Error for a reference index out of range, a non-finite position, a negative or
// non-finite recall distance, or an N < 1.
EvalResult evaluate(std::span<const EvalQuery> queries, std::span<const EvalFrame> references,
                    const EvalOptions& options = {});

// The evaluation as text: Markdown tables for people (one method, or several side by side as in
// the paper's Tables I-II), CSV and JSON for scripts.
// A GitHub Markdown table, one line per room and the total: metres with 2 decimals, percentages
// with 1, "-" where undefined; a heading with the title (none when empty) and notes on Recall@N and
// on queries without a ground-truth room.
FMLOC_API std::string to_markdown(const EvalResult& result, std::string_view title);

// A header and one line per room and the total, full precision, an empty field where undefined.
FMLOC_API std::string to_csv(const EvalResult& result);

// {"options": {...}, "rows": [rooms..., total]} with the fields of RoomRow; undefined is null.
FMLOC_API std::string to_json(const EvalResult& result);

// The paper's layout: one line per (name, result) method, for each room of any method and the
// total a mean-error and a room-detection column; the best value of each column is bold.
FMLOC_API std::string comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods);

// One line per method over all queries: mean and median error, room detection and Recall@N (the
// options of the first method), the best of each column bold, and a note on the distance.
FMLOC_API std::string recall_comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods);

}  // namespace fmloc
