#pragma once
// Sequence filtering over the map (fmloc localize --filter): a hidden Markov model whose states are
// the map's reference frames. A query frame's scores under a mode (localize/method_rankings.hpp)
// are its evidence, the map's geometry its transitions (filter/transitions.hpp).
//
// Emissions: the likelihood of frame t at reference r is exp(score(t, r) / τ), one temperature τ
// per mode (emission_temperature). A mode scores a candidate set only (semantic and clip-global:
// the kFilterCandidates best references; local and joint: the verified candidates); every other
// reference gets the likelihood of the lowest candidate score, so evidence never rules a state out.
// Transitions: T' = (1 - ε) T + ε / N with the floor ε = kTransitionFloor, so that the filter
// recovers when the robot is carried elsewhere.
//
// The forward filter is online: the posterior of frame t uses only frames <= t. Smoothing
// (forward-backward) gives every frame the posterior given the whole sequence.
//
// Cost per frame: a belief lists at most kMaxTrackedStates states with their probabilities; every
// other state has one shared background probability. T being doubly stochastic, the background
// stays uniform under prediction, so a step costs O(listed states · neighbours + candidates),
// whatever the number of references. While the listed states are not pruned (always when the map
// has at most kMaxTrackedStates references) the filter is the exact HMM; beyond that the least
// probable listed states fold into the background.
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "filter/transitions.hpp"
#include "localize/method_rankings.hpp"

namespace fmloc {

inline constexpr double kTransitionFloor = 1e-2;
inline constexpr int kMaxTrackedStates = 4096;
inline constexpr int kFilterCandidates = 64;

// τ of each mode, in the units of its score: S_sem for semantic, inliers for local, S_sem + Ŝ_pat
// for joint, the cosine for clip-global, 1 - d^2 / 2 for netvlad, minus the z-score for patchnetvlad.
double emission_temperature(MatchMode method);

struct FilterParameters {
  double temperature = 1;               // τ
  double floor = kTransitionFloor;      // ε
  int max_states = kMaxTrackedStates;   // listed states kept after each step
};

// A probability over the states: `listed` ones with their own, every other with `background`.
struct Belief {
  int states = 0;
  double background = 0;
  std::vector<std::pair<int, double>> listed;  // (state, probability), in no particular order

  // The n most probable states, most probable first, equal probabilities by the lower state.
  std::vector<std::pair<int, double>> most_probable(int n) const;
};

// Values per state over a whole state space, reset only where they were set, so that a step costs
// what it touches. `sum` starts at 0, `value` unset.
class StateScratch {
 public:
  explicit StateScratch(int states) : sum_(states, 0.0), value_(states, kUnset), used_(states, 0) {}
  void add(int s, double v) {
    touch(s);
    sum_[s] += v;
  }
  void set(int s, double v) {
    touch(s);
    value_[s] = v;
  }
  void touch(int s) {
    if (!used_[s]) {
      used_[s] = 1;
      touched_.push_back(s);
    }
  }
  double sum(int s) const { return sum_[s]; }
  double value_or(int s, double otherwise) const { return value_[s] == kUnset ? otherwise : value_[s]; }
  const std::vector<int>& touched() const { return touched_; }  // in the order first touched
  void clear();

 private:
  static constexpr double kUnset = -1;  // every value set is a probability or a likelihood, >= 0
  std::vector<double> sum_, value_;
  std::vector<std::uint8_t> used_;
  std::vector<int> touched_;
};

// The forward filter, one frame at a time. The graph must outlive it.
class ForwardFilter {
 public:
  ForwardFilter(const TransitionGraph& graph, FilterParameters parameters);
  // The posterior after one more frame, whose evidence is its candidates' scores (each reference
  // at most once; none: the frame tells nothing).
  const Belief& update(std::span<const RankedReference> candidates);
  const Belief& belief() const { return belief_; }

 private:
  const TransitionGraph& graph_;
  FilterParameters parameters_;
  Belief belief_;
  bool started_ = false;
  StateScratch scratch_;
};

// The posteriors of every frame given the whole sequence (forward-backward).
std::vector<Belief> smooth(const TransitionGraph& graph, const FilterParameters& parameters,
                           std::span<const std::vector<RankedReference>> frames);

}  // namespace fmloc
