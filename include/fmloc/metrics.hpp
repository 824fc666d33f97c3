#pragma once
// The localization metrics of the paper's section IV (Tables I-II), per ground-truth room of the
// query and over the whole query trajectory: the translation error between a query's true position
// and the position of its rank-1 reference, the room detection rate, and Recall@N at a distance.
// Where results carry a 6-DoF estimate of each query's pose (hloc's poses), also the estimate's
// translation and rotation error and the pose recall at hloc's benchmark thresholds.
#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/core.hpp"
#include "fmloc/results.hpp"

namespace fmloc {

// A posed image with its annotated room ("" = not annotated).
struct FMLOC_API EvalFrame {
  std::array<double, 3> position;  // metres
  std::string room;
  // Camera-to-world x, y, z, w; nullopt: the ground truth has none (the VPR layout).
  std::optional<std::array<double, 4>> orientation;
};

struct FMLOC_API EvalQuery {
  EvalFrame truth;
  std::vector<int> ranked_references;  // indices into the references, best first; empty = refused
  std::optional<Pose> estimate;         // a 6-DoF estimate of the query's pose, camera-to-world
};

struct FMLOC_API EvalOptions {
  double recall_distance_m = 1.0;         // a reference this close (or closer) is a hit
  std::vector<int> recall_ns = {1, 5, 10};
  ResultsFormat results_format = ResultsFormat::Auto;  // how fmloc eval reads --results
};

// hloc's benchmark thresholds of the pose recall: (metres, degrees), each strict (<).
inline constexpr std::array<std::pair<double, double>, 3> kPoseRecallThresholds = {{{0.25, 2}, {0.5, 5}, {5, 10}}};

// The errors of 6-DoF pose estimates against the ground truth. Undefined values are NaN.
struct FMLOC_API PoseErrors {
  int estimated = 0;                                  // queries with an estimate
  double mean_translation_m = 0, median_translation_m = 0;  // over the estimated queries
  double mean_rotation_deg = 0, median_rotation_deg = 0;    // NaN where the ground truth has no orientation
  // Per kPoseRecallThresholds: share of the queries whose estimate is within both (only the
  // translation where the ground truth has no orientation); a query without an estimate fails.
  std::vector<double> recall_pct;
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
  std::optional<PoseErrors> pose;  // only where some query has an estimate
};

struct FMLOC_API EvalResult {
  std::vector<RoomRow> rooms;  // one per ground-truth room of the queries, sorted by name
  RoomRow total;               // all queries, the unlabelled ones included; room = "total"
  EvalOptions options;
  bool rotation_evaluated = false;  // some query has an estimate and every one's ground truth an orientation
};

// Throws fmloc::Error for a reference index out of range, a non-finite position or estimate, a
// negative or non-finite recall distance, or an N < 1.
FMLOC_API EvalResult evaluate(std::span<const EvalQuery> queries, std::span<const EvalFrame> references,
                    const EvalOptions& options = {});

// The evaluation as text: Markdown tables for people (one method, or several side by side as in
// the paper's Tables I-II), CSV and JSON for scripts.
// A GitHub Markdown table, one line per room and the total: metres with 2 decimals, percentages
// with 1, "-" where undefined; a heading with the title (none when empty) and notes on Recall@N and
// on queries without a ground-truth room. With pose estimates, that table is headed as the error to
// the matched reference (the paper's), and a second one gives the estimates' errors.
FMLOC_API std::string to_markdown(const EvalResult& result, std::string_view title);

// A header and one line per room and the total, full precision, an empty field where undefined;
// with pose estimates, their columns too.
FMLOC_API std::string to_csv(const EvalResult& result);

// {"options": {...}, "rows": [rooms..., total]} with the fields of RoomRow; undefined is null. With
// pose estimates each row also has pose_estimated, pose_translation_error_m {mean, median},
// pose_rotation_error_deg {mean, median} (where evaluated) and pose_recall_pct, and the options
// pose_recall_thresholds and rotation_evaluated.
FMLOC_API std::string to_json(const EvalResult& result);

// The paper's layout: one line per (name, result) method, for each room of any method and the
// total a mean-error and a room-detection column; the best value of each column is bold.
FMLOC_API std::string comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods);

// One line per method over all queries: mean and median error, room detection and Recall@N (the
// options of the first method), the best of each column bold, and a note on the distance.
FMLOC_API std::string recall_comparison_markdown(std::span<const std::pair<std::string, EvalResult>> methods);

}  // namespace fmloc
