#include "match/similarity.hpp"

#include <fmt/format.h>

#include "fmloc/core.hpp"

namespace fmloc {

double object_similarity(std::span<const ObjectScore> query, std::span<const ObjectScore> reference) {
  double sum = 0;
  for (const ObjectScore& q : query)
    for (const ObjectScore& r : reference)
      if (q.label == r.label) {
        sum += score_ratio(q.score, r.score);
        break;
      }
  return sum;
}

double room_similarity(std::span<const float> query, std::span<const float> reference, double theta) {
  if (theta >= 1) return 0;
  if (query.size() != reference.size())
    throw Error(fmt::format("room similarity: embeddings of {} and {} values", query.size(), reference.size()));
  double x = 0;
  for (std::size_t d = 0; d < query.size(); ++d) x += double(query[d]) * reference[d];
  return x > theta ? (x - theta) / (1 - theta) : 0;
}

Similarity semantic_similarity(const Descriptor& query, const Descriptor& reference, const RoomTable& rooms,
                               double theta) {
  const double object = object_similarity(query.objects, reference.objects);
  const double room = query.room < 0 || reference.room < 0
                          ? 0
                          : room_similarity(rooms.embeddings[query.room], rooms.embeddings[reference.room], theta);
  return {object + room, object, room};
}

}  // namespace fmloc
