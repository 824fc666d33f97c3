#pragma once
// The evaluation as text: Markdown tables for people (one method, or several side by side as in
// the paper's Tables I-II), CSV and JSON for scripts.
#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "eval/evaluation.hpp"

namespace fmloc {

// A GitHub Markdown table, one line per room and the total: metres with 2 decimals, percentages
// with 1, "-" where undefined; a heading with the title (none when empty) and notes on Recall@N and
// on queries without a ground-truth room.
std::string to_markdown(const EvalResult& result, std::string_view title);

// A header and one line per room and the total, full precision, an empty field where undefined.
std::string to_csv(const EvalResult& result);

// {"options": {...}, "rows": [rooms..., total]} with the fields of RoomRow; undefined is null.
std::string to_json(const EvalResult& result);

// The paper's layout: one line per (name, result) method, for each room of any method and the
// total a mean-error and a room-detection column; the best value of each column is bold.
std::string comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods);

// One line per method over all queries: mean and median error, room detection and Recall@N (the
// options of the first method), the best of each column bold, and a note on the distance.
std::string recall_comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods);

}  // namespace fmloc
