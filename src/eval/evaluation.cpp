#include "fmloc/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <optional>

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "io/median.hpp"
#include "io/quaternion.hpp"

namespace fmloc {
namespace {

constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

double percent(int count, int of) { return of == 0 ? kUndefined : 100.0 * count / of; }

void check_position(const EvalFrame& frame, std::string_view what, size_t index) {
  if (!std::all_of(frame.position.begin(), frame.position.end(), [](double v) { return std::isfinite(v); }))
    throw Error(fmt::format("evaluate: {} {} has a non-finite position", what, index));
}

double mean(const std::vector<double>& values) {
  return values.empty() ? kUndefined : std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

void check_estimate(const EvalQuery& query, size_t index) {
  if (!query.estimate) return;
  const auto finite = [](const auto& values) { return std::ranges::all_of(values, [](double v) { return std::isfinite(v); }); };
  if (!finite(query.estimate->t) || !finite(query.estimate->q) || std::ranges::all_of(query.estimate->q, [](double v) { return v == 0; }))
    throw Error(fmt::format("evaluate: query {} has a non-finite or zero pose estimate", index));
}

// The estimates' errors over the queries; rotation only where `oriented`.
PoseErrors pose_errors(std::span<const EvalQuery* const> queries, bool oriented) {
  PoseErrors pose;
  std::vector<double> translations, rotations;
  std::vector<int> hits(kPoseRecallThresholds.size(), 0);
  for (const EvalQuery* query : queries) {
    if (!query->estimate) continue;
    const double t = distance(query->estimate->t, query->truth.position);
    const double r = oriented ? angle_between_deg(*query->truth.orientation, query->estimate->q) : 0;
    translations.push_back(t);
    if (oriented) rotations.push_back(r);
    for (size_t i = 0; i < hits.size(); ++i)
      if (t < kPoseRecallThresholds[i].first && r < kPoseRecallThresholds[i].second) ++hits[i];
  }
  pose.estimated = static_cast<int>(translations.size());
  pose.mean_translation_m = mean(translations);
  pose.median_translation_m = median(std::move(translations));
  pose.mean_rotation_deg = oriented ? mean(rotations) : kUndefined;
  pose.median_rotation_deg = oriented ? median(std::move(rotations)) : kUndefined;
  for (int h : hits) pose.recall_pct.push_back(percent(h, static_cast<int>(queries.size())));
  return pose;
}

void check_inputs(std::span<const EvalQuery> queries, std::span<const EvalFrame> references,
                  const EvalOptions& options) {
  if (!std::isfinite(options.recall_distance_m) || options.recall_distance_m < 0)
    throw Error(fmt::format("evaluate: the recall distance must be a finite number of metres >= 0, not {}",
                            options.recall_distance_m));
  for (int n : options.recall_ns)
    if (n < 1) throw Error(fmt::format("evaluate: Recall@N needs N >= 1, not {}", n));
  for (size_t r = 0; r < references.size(); ++r) check_position(references[r], "reference", r);
  for (size_t q = 0; q < queries.size(); ++q) {
    check_position(queries[q].truth, "query", q);
    check_estimate(queries[q], q);
    for (int r : queries[q].ranked_references)
      if (r < 0 || static_cast<size_t>(r) >= references.size())
        throw Error(fmt::format("evaluate: query {} ranks reference {}, but there are {} references", q, r,
                                references.size()));
  }
}

RoomRow summarize(std::string room, std::span<const EvalQuery* const> queries,
                  std::span<const EvalFrame> references, const EvalOptions& options, std::optional<bool> oriented) {
  RoomRow row;
  row.room = std::move(room);
  row.queries = static_cast<int>(queries.size());
  std::vector<double> errors;
  std::vector<int> recall_hits(options.recall_ns.size(), 0);
  int correct_rooms = 0;
  for (const EvalQuery* query : queries) {
    const auto& ranking = query->ranked_references;
    if (query->truth.room.empty()) ++row.unlabelled;
    if (!ranking.empty()) {
      const EvalFrame& best = references[ranking.front()];
      errors.push_back(distance(query->truth.position, best.position));
      if (!query->truth.room.empty() && best.room == query->truth.room) ++correct_rooms;
    }
    // The rank of the first reference within the recall distance decides every Recall@N at once.
    const auto first_hit = std::find_if(ranking.begin(), ranking.end(), [&](int r) {
      return distance(query->truth.position, references[r].position) <= options.recall_distance_m;
    });
    if (first_hit != ranking.end())
      for (size_t i = 0; i < options.recall_ns.size(); ++i)
        if (first_hit - ranking.begin() < options.recall_ns[i]) ++recall_hits[i];
  }
  row.localized = static_cast<int>(errors.size());
  row.mean_error_m = mean(errors);
  row.median_error_m = median(std::move(errors));
  row.room_detection_pct = percent(correct_rooms, row.queries - row.unlabelled);
  for (int hits : recall_hits) row.recall_pct.push_back(percent(hits, row.queries));
  if (oriented) row.pose = pose_errors(queries, *oriented);
  return row;
}

}  // namespace

EvalResult evaluate(std::span<const EvalQuery> queries, std::span<const EvalFrame> references,
                    const EvalOptions& options) {
  check_inputs(queries, references, options);
  std::map<std::string, std::vector<const EvalQuery*>> by_room;
  std::vector<const EvalQuery*> all;
  for (const EvalQuery& query : queries) {
    if (!query.truth.room.empty()) by_room[query.truth.room].push_back(&query);
    all.push_back(&query);
  }
  // Rotation errors need every estimated query's true orientation; nullopt: no estimates at all.
  std::optional<bool> oriented;
  for (const EvalQuery& query : queries)
    if (query.estimate) oriented = oriented.value_or(true) && query.truth.orientation.has_value();
  EvalResult result;
  result.options = options;
  result.rotation_evaluated = oriented.value_or(false);
  for (auto& [room, members] : by_room) result.rooms.push_back(summarize(room, members, references, options, oriented));
  result.total = summarize("total", all, references, options, oriented);
  return result;
}

}  // namespace fmloc
