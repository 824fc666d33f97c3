#pragma once
// FM-Loc's semantic similarity of two descriptors (paper, eq. 2-4): S = S_obj + S_room.
#include <span>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "fmloc/descriptor.hpp"  // kDefaultRoomThreshold

namespace fmloc {

struct Similarity {
  double total, object, room;  // total = object + room
};

// Eq. 3: the sum, over the labels in both lists, of min(s_i, s_j) / max(s_i, s_j), added in the
// order of the query's list.
double object_similarity(std::span<const ObjectScore> query, std::span<const ObjectScore> reference);

// One term of eq. 3; scores are positive.
inline double score_ratio(float a, float b) { return a < b ? double(a) / b : double(b) / a; }

// Eq. 4 on two room embeddings: f(x) = (x - θ) / (1 - θ) for x > θ, else 0, with x their dot
// product. θ >= 1 turns the room term off (always 0, no division by zero).
double room_similarity(std::span<const float> query, std::span<const float> reference, double theta);

// Eq. 2 for two valid descriptors whose rooms index `rooms`; a missing room (-1) scores 0.
Similarity semantic_similarity(const Descriptor& query, const Descriptor& reference, const RoomTable& rooms,
                               double theta);

}  // namespace fmloc
