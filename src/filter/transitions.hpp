#pragma once
// The transitions of the sequence filter (filter/sequence_filter.hpp): how likely the camera moves
// from one reference frame's place to another's between two query frames. The map's geometry
// decides them:
//  * With reference poses, a Gaussian in the distance d of the two camera positions,
//    exp(-d² / (2 M²)), M the motion scale (metres per frame), over each reference's
//    kTransitionNeighbours nearest references within kTransitionRadius · M (and the references
//    that have it among theirs: the graph is symmetric). A grid of cells of that radius finds them,
//    so the precompute costs O(references · neighbours), never references².
//  * The room graph: two rooms connect where references of the two lie within kRoomLinkDistance
//    of each other; no transition joins references of rooms that do not connect (a reference
//    without a room joins any).
//  * Without reference poses (any frame lacks one), the same Gaussian in the distance along the
//    map's order, |i - j| references.
// The symmetric kernel is balanced (symmetric Sinkhorn-Knopp, D W D) into a doubly stochastic
// matrix T: every row sums to 1, so the filter keeps its probability, and every column too, so the
// uniform belief stays uniform and a place is not favoured because many references crowd around it.
// That is also what lets the filter treat the states it does not track as one uniform background.
#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

inline constexpr int kTransitionNeighbours = 32;
inline constexpr double kTransitionRadius = 3;      // in motion scales: exp(-4.5) = 1.1% at the edge
inline constexpr double kRoomLinkDistance = 1.5;    // metres

// Where a reference frame was taken, as far as the map knows.
struct ReferencePlace {
  std::optional<std::array<double, 3>> position;  // metres
  std::optional<std::string> room;                // its annotated (ground-truth) room
};

// One transition: to `state` with `probability`.
struct Transition {
  int state;
  double probability;
  bool operator==(const Transition&) const = default;
};

// A symmetric, doubly stochastic sparse matrix T over the states (the references), by rows.
class TransitionGraph {
 public:
  // The map's geometry as above. Throws fmloc::Error for a motion scale that is not positive and
  // finite, or no places.
  static TransitionGraph of_places(std::span<const ReferencePlace> places, double motion_m);

  // The motion scale of the map's own reference run: the median distance between consecutive
  // references (in the places' order, the map's) in metres; 1 (reference along the map's order)
  // when any place lacks a position, as of_places then counts. Throws fmloc::Error for no places.
  static double typical_motion(std::span<const ReferencePlace> places);

  // A symmetric weight of each listed pair (i, j) (and (j, i)), balanced as of_places balances its
  // Gaussian; every state keeps itself with weight 1 unless the list gives another. For hand-made
  // cases (tests).
  struct Weight {
    int from, to;
    double weight;
  };
  static TransitionGraph of_weights(int states, std::span<const Weight> weights);

  // Several maps' graphs as one over their states one after the other (parts[0]'s first): no
  // transition joins two parts but the links', each a transition between two states as strong as
  // the stronger end's likeliest move (as if the two were neighbours), balanced again. Throws
  // fmloc::Error for no states or a link out of range.
  struct Link {
    int a, b;
  };
  static TransitionGraph joined(std::span<const TransitionGraph> parts, std::span<const Link> links);

  int size() const { return static_cast<int>(row_begin_.size()) - 1; }
  // T(i, ·): the states i moves to, in increasing order, with their probabilities. T is symmetric,
  // so these are also the states that move to i.
  std::span<const Transition> from(int state) const {
    return {transitions_.data() + row_begin_[state], transitions_.data() + row_begin_[state + 1]};
  }
  std::size_t transitions() const { return transitions_.size(); }
  // The room graph's links: pairs of room names, each once, the smaller name first (with poses and rooms only).
  const std::vector<std::pair<std::string, std::string>>& room_links() const { return room_links_; }

  // The graph as bytes (filter/transition_bytes.cpp, docs/formats.md), so that a map can keep it,
  // and back: of_bytes checks everything (sizes, states in range and rows sorted, T symmetric,
  // probabilities finite with rows summing to 1, room links sorted) and throws fmloc::Error
  // starting with `what` for bytes that are not such a graph.
  std::vector<std::byte> bytes() const;
  static TransitionGraph of_bytes(std::span<const std::byte> bytes, std::string_view what);
  bool operator==(const TransitionGraph&) const = default;

 private:
  // rows[i]: (j, w) with w = w(j, i) > 0, i itself included, in any order, a state listed twice
  // with the same weight; made doubly stochastic.
  TransitionGraph(const std::vector<std::vector<Transition>>& rows, std::vector<std::pair<std::string, std::string>> links);
  // The same as CSR arrays, each row sorted by state, each state once.
  TransitionGraph(std::vector<std::size_t> row_begin, std::vector<Transition> transitions,
                  std::vector<std::pair<std::string, std::string>> links);
  TransitionGraph() = default;
  void balance();  // D W D, W the transitions as given

  std::vector<std::size_t> row_begin_;
  std::vector<Transition> transitions_;
  std::vector<std::pair<std::string, std::string>> room_links_;
};

}  // namespace fmloc
