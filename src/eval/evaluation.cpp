#include "fmloc/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include <fmt/format.h>

#include "fmloc/error.hpp"
#include "io/median.hpp"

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
    for (int r : queries[q].ranked_references)
      if (r < 0 || static_cast<size_t>(r) >= references.size())
        throw Error(fmt::format("evaluate: query {} ranks reference {}, but there are {} references", q, r,
                                references.size()));
  }
}

RoomRow summarize(std::string room, std::span<const EvalQuery* const> queries,
                  std::span<const EvalFrame> references, const EvalOptions& options) {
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
  row.mean_error_m = errors.empty() ? kUndefined : std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size();
  row.median_error_m = median(std::move(errors));
  row.room_detection_pct = percent(correct_rooms, row.queries - row.unlabelled);
  for (int hits : recall_hits) row.recall_pct.push_back(percent(hits, row.queries));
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
  EvalResult result;
  result.options = options;
  for (auto& [room, members] : by_room) result.rooms.push_back(summarize(room, members, references, options));
  result.total = summarize("total", all, references, options);
  return result;
}

}  // namespace fmloc
