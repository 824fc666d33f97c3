#pragma once
// Retrieval (paper, section III-B): the reference images most similar to a query under eq. 2.
#include <limits>
#include <span>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "match/similarity.hpp"

namespace fmloc {

struct Match {
  int reference;  // index into the reference descriptors
  Similarity score;
};

inline constexpr double kNoMinScore = -std::numeric_limits<double>::infinity();

// The reference descriptors of a map, indexed for top_n. A query shares object labels with few
// references, and the room term depends only on a reference's room, so a query costs one posting
// walk per query label plus one room comparison per distinct reference room. Results are those of
// top_n_brute_force, bit for bit.
class ReferenceIndex {
 public:
  // Throws fmloc::Error naming the first invalid reference, or for a θ that is not finite.
  ReferenceIndex(std::span<const Descriptor> references, const RoomTable& rooms,
                 double theta = kDefaultRoomThreshold);

  // The n references most similar to `query`, best first, equal totals in reference order; empty
  // when even the best total is below min_score (the query is "unknown"). query.room indexes
  // query_rooms, which may be the references' table or one that has grown since. Safe to call from
  // several threads at once.
  std::vector<Match> top_n(const Descriptor& query, const RoomTable& query_rooms, int n,
                           double min_score = kNoMinScore) const;

  int size() const { return static_cast<int>(room_group_.size()); }

 private:
  struct Posting {
    int reference;
    float score;
  };

  int room_group_count() const { return static_cast<int>(group_embeddings_.size()); }

  double theta_;
  // The postings of label l, in reference order: postings_[posting_begin_[l] .. posting_begin_[l + 1]).
  std::vector<int> posting_begin_;
  std::vector<Posting> postings_;
  // The distinct rooms of the references (groups), and a last group for references without a room.
  std::vector<std::vector<float>> group_embeddings_;
  std::vector<int> room_group_;  // per reference
  // The references of group g, in order: group_members_[member_begin_[g] .. member_begin_[g + 1]).
  std::vector<int> member_begin_;
  std::vector<int> group_members_;
};

// The definition top_n follows: semantic_similarity with every reference, stably sorted by total.
// query.room and the references' rooms all index `rooms`.
std::vector<Match> top_n_brute_force(std::span<const Descriptor> references, const Descriptor& query,
                                     const RoomTable& rooms, double theta, int n, double min_score = kNoMinScore);

}  // namespace fmloc
