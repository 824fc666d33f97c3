#include "match/matcher.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "fmloc/core.hpp"
#include "io/best_k.hpp"

namespace fmloc {
namespace {

void check_theta(double theta) {
  if (!std::isfinite(theta)) throw Error(fmt::format("matcher: the room threshold θ must be finite, not {}", theta));
}

void check_references(std::span<const Descriptor> references, const RoomTable& rooms) {
  for (std::size_t r = 0; r < references.size(); ++r)
    if (const std::string problem = descriptor_problem(references[r], rooms.size()); !problem.empty())
      throw Error(fmt::format("matcher: reference {}: {}", r, problem));
}

void check_query(const Descriptor& query, const RoomTable& rooms, int n) {
  if (const std::string problem = descriptor_problem(query, rooms.size()); !problem.empty())
    throw Error(fmt::format("matcher: query: {}", problem));
  if (n < 0) throw Error(fmt::format("matcher: the number of matches must not be negative, not {}", n));
}

Match make_match(int reference, double object, double room) { return {reference, {object + room, object, room}}; }

// Ranked matches: empty when the best is below min_score.
std::vector<Match> unless_unknown(std::vector<Match> ranked, double min_score) {
  if (!ranked.empty() && ranked.front().score.total < min_score) ranked.clear();
  return ranked;
}

// Groups values by key in a stable counting sort: emit_all(emit) calls emit(key, value) for every
// value, the same way each time; afterwards the values of key k are out[begin[k] .. begin[k + 1]).
template <class T, class EmitAll>
void group_by_key(int key_count, EmitAll emit_all, std::vector<int>& begin, std::vector<T>& out) {
  begin.assign(key_count + 1, 0);
  emit_all([&](int key, const T&) { ++begin[key + 1]; });
  std::partial_sum(begin.begin(), begin.end(), begin.begin());
  out.resize(begin.back());
  std::vector<int> next(begin.begin(), begin.end() - 1);
  emit_all([&](int key, const T& value) { out[next[key]++] = value; });
}

}  // namespace

ReferenceIndex::ReferenceIndex(std::span<const Descriptor> references, const RoomTable& rooms, double theta)
    : theta_(theta) {
  check_theta(theta);
  check_references(references, rooms);
  const int reference_count = static_cast<int>(references.size());

  int label_count = 0;
  for (const Descriptor& reference : references)
    for (const ObjectScore& object : reference.objects) label_count = std::max(label_count, object.label + 1);
  group_by_key<Posting>(
      label_count,
      [&](auto emit) {
        for (int r = 0; r < reference_count; ++r)
          for (const ObjectScore& object : references[r].objects) emit(object.label, Posting{r, object.score});
      },
      posting_begin_, postings_);

  std::vector<int> group_of_room(rooms.size(), -1);
  room_group_.resize(reference_count);
  for (const Descriptor& reference : references)
    if (reference.room >= 0 && group_of_room[reference.room] < 0) {
      group_of_room[reference.room] = room_group_count();
      group_embeddings_.push_back(rooms.embeddings[reference.room]);
    }
  for (int r = 0; r < reference_count; ++r)
    room_group_[r] = references[r].room >= 0 ? group_of_room[references[r].room] : room_group_count();
  group_by_key<int>(
      room_group_count() + 1,
      [&](auto emit) {
        for (int r = 0; r < reference_count; ++r) emit(room_group_[r], r);
      },
      member_begin_, group_members_);
}

std::vector<Match> ReferenceIndex::top_n(const Descriptor& query, const RoomTable& query_rooms, int n,
                                         double min_score) const {
  check_query(query, query_rooms, n);
  std::vector<double> room(room_group_count() + 1, 0.0);
  if (query.room >= 0)
    for (int g = 0; g < room_group_count(); ++g)
      room[g] = room_similarity(query_rooms.embeddings[query.room], group_embeddings_[g], theta_);

  // S_obj, added per reference in the order of the query's labels, as object_similarity does. Every
  // ratio is positive, so a sum that is still 0 marks a reference no posting touched. The sums live
  // in a buffer of the thread's, all 0 between calls: a million references' would otherwise be
  // allocated and cleared per query.
  thread_local std::vector<double> object;
  thread_local std::vector<int> touched;
  if (object.size() < static_cast<std::size_t>(size())) object.resize(size(), 0.0);
  touched.clear();
  const int label_count = static_cast<int>(posting_begin_.size()) - 1;
  for (const ObjectScore& q : query.objects) {
    if (q.label >= label_count) continue;
    for (int p = posting_begin_[q.label]; p < posting_begin_[q.label + 1]; ++p) {
      double& sum = object[postings_[p].reference];
      if (sum == 0) touched.push_back(postings_[p].reference);
      sum += score_ratio(q.score, postings_[p].score);
    }
  }

  // The best `wanted` of the candidates, without sorting a million of them.
  const int wanted = std::min(n, size());
  const auto better = [](const Match& a, const Match& b) {
    return a.score.total > b.score.total || (a.score.total == b.score.total && a.reference < b.reference);
  };
  BestK<Match, decltype(better)> best(wanted, static_cast<std::size_t>(size()), better);
  for (const int r : touched) best.offer(make_match(r, object[r], room[room_group_[r]]));
  // The untouched references of a group all score room[g]; only its first `wanted` can rank.
  for (int g = 0; g <= room_group_count(); ++g) {
    int taken = 0;
    for (int m = member_begin_[g]; m < member_begin_[g + 1] && taken < wanted; ++m) {
      const int r = group_members_[m];
      if (object[r] == 0) {
        best.offer(make_match(r, 0.0, room[g]));
        ++taken;
      }
    }
  }
  for (const int r : touched) object[r] = 0;
  return unless_unknown(std::move(best).best_first(), min_score);
}

std::vector<Match> top_n_brute_force(std::span<const Descriptor> references, const Descriptor& query,
                                     const RoomTable& rooms, double theta, int n, double min_score) {
  check_theta(theta);
  check_references(references, rooms);
  check_query(query, rooms, n);
  std::vector<Match> all;
  all.reserve(references.size());
  for (std::size_t r = 0; r < references.size(); ++r)
    all.push_back({static_cast<int>(r), semantic_similarity(query, references[r], rooms, theta)});
  std::ranges::stable_sort(all, std::greater{}, [](const Match& m) { return m.score.total; });
  all.resize(std::min<std::size_t>(n, all.size()));
  return unless_unknown(std::move(all), min_score);
}

}  // namespace fmloc
