#include "filter/sequence_filter.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

// A frame's likelihoods relative to its best candidate's: exp((score - best) / τ) per candidate,
// `other` for every other state (the lowest candidate score's).
struct Emission {
  std::vector<std::pair<int, double>> factors;
  double other = 1;
};

Emission emission_of(std::span<const RankedReference> candidates, double temperature) {
  Emission e;
  if (candidates.empty()) return e;
  const auto [worst, best] = std::ranges::minmax(candidates, {}, &RankedReference::score);
  for (const RankedReference& c : candidates) e.factors.emplace_back(c.reference, std::exp((c.score - best.score) / temperature));
  e.other = std::exp((worst.score - best.score) / temperature);
  return e;
}

// Keeps the `keep` largest listed values; returns the sum of the others.
double prune(std::vector<std::pair<int, double>>& listed, int keep) {
  if (listed.size() <= static_cast<std::size_t>(keep)) return 0;
  const auto larger = [](const auto& a, const auto& b) { return a.second != b.second ? a.second > b.second : a.first < b.first; };
  std::nth_element(listed.begin(), listed.begin() + keep, listed.end(), larger);
  double pruned = 0;
  for (auto it = listed.begin() + keep; it != listed.end(); ++it) pruned += it->second;
  listed.resize(keep);
  return pruned;
}

// Divides a belief's listed values and background (for `states` states) by their total.
void normalize(Belief& belief, std::vector<std::pair<int, double>> listed, double background) {
  const std::size_t unlisted = belief.states - listed.size();
  double total = unlisted * background;
  for (const auto& [s, v] : listed) total += v;
  if (!(total > 0 && std::isfinite(total)))
    throw Error("sequence filter: the evidence gives every state probability 0 (a transition floor of 0?)");
  for (auto& [s, v] : listed) v /= total;
  belief.listed = std::move(listed);
  belief.background = unlisted > 0 ? background / total : 0;
}

void check(const FilterParameters& p) {
  if (!(p.temperature > 0 && std::isfinite(p.temperature)))
    throw Error(fmt::format("sequence filter: the temperature must be positive, not {}", p.temperature));
  if (!(p.floor >= 0 && p.floor < 1)) throw Error(fmt::format("sequence filter: the floor must be in [0, 1), not {}", p.floor));
  if (p.max_states < 1) throw Error(fmt::format("sequence filter: max_states must be at least 1, not {}", p.max_states));
}

}  // namespace

double emission_temperature(MatchMode method) {
  switch (method) {
    case MatchMode::Semantic: return 0.5;
    case MatchMode::Local: return 4;
    case MatchMode::Joint: return 0.5;
    case MatchMode::ClipGlobal: return 0.002;
    // Not calibrated on the synthetic floor, which has no images: NetVLAD's 1 - d^2 / 2 spreads
    // over about a tenth between near and far references of a real run (CLIP's cosine over a
    // hundredth, hence 0.002 there), Patch-NetVLAD's z-scores over about 1 (as S_sem).
    case MatchMode::NetVlad: return 0.02;
    case MatchMode::PatchNetVlad: return 0.5;
  }
  throw Error("emission_temperature: not a method");
}

std::vector<std::pair<int, double>> Belief::most_probable(int n) const {
  const auto before = [](const auto& a, const auto& b) { return a.second != b.second ? a.second > b.second : a.first < b.first; };
  std::vector<std::pair<int, double>> out = listed;
  // The background states come in state order, so the first n unlisted ones are all that can rank.
  std::vector<int> ids;
  for (const auto& [s, p] : listed) ids.push_back(s);
  std::ranges::sort(ids);
  for (int s = 0, added = 0; s < states && added < n; ++s)
    if (!std::ranges::binary_search(ids, s)) {
      out.emplace_back(s, background);
      ++added;
    }
  const auto end = out.begin() + std::min<std::size_t>(out.size(), std::max(n, 0));
  std::partial_sort(out.begin(), end, out.end(), before);
  out.erase(end, out.end());
  return out;
}

void StateScratch::clear() {
  for (const int s : touched_) {
    sum_[s] = 0;
    value_[s] = kUnset;
    used_[s] = 0;
  }
  touched_.clear();
}

ForwardFilter::ForwardFilter(const TransitionGraph& graph, FilterParameters parameters)
    : graph_(graph), parameters_(parameters), scratch_(graph.size()) {
  check(parameters_);
  belief_.states = graph.size();
  belief_.background = 1.0 / graph.size();
}

const Belief& ForwardFilter::update(std::span<const RankedReference> candidates) {
  const int n = belief_.states;
  const double floor = parameters_.floor;
  // Prediction with T' = (1 - ε) T + ε / N of background + listed deviations: T's columns sum to
  // 1, so the background stays the background and only the deviations spread.
  const double b = belief_.background;
  if (started_)
    for (const auto& [i, x] : belief_.listed)
      for (const Transition& t : graph_.from(i)) scratch_.add(t.state, t.probability * (x - b));
  const double predicted_background = started_ ? (1 - floor) * b + floor / n : 1.0 / n;
  const Emission e = emission_of(candidates, parameters_.temperature);
  for (const auto& [r, f] : e.factors) {
    if (r < 0 || r >= n) throw Error(fmt::format("sequence filter: candidate reference {} is not a state", r));
    scratch_.set(r, f);
  }
  std::vector<std::pair<int, double>> listed;
  listed.reserve(scratch_.touched().size());
  for (const int s : scratch_.touched()) {
    const double predicted = std::max(0.0, predicted_background + (1 - floor) * scratch_.sum(s));
    listed.emplace_back(s, predicted * scratch_.value_or(s, e.other));
  }
  const std::size_t untouched = n - listed.size();
  scratch_.clear();
  // States pruned from the list join the untouched ones in the background, with their mass.
  const double pruned = prune(listed, parameters_.max_states);
  const std::size_t unlisted = n - listed.size();
  const double background = unlisted > 0 ? (pruned + untouched * predicted_background * e.other) / unlisted : 0;
  normalize(belief_, std::move(listed), background);
  started_ = true;
  return belief_;
}

std::vector<Belief> smooth(const TransitionGraph& graph, const FilterParameters& parameters,
                           std::span<const std::vector<RankedReference>> frames) {
  std::vector<Belief> out;
  ForwardFilter forward(graph, parameters);
  for (const std::vector<RankedReference>& frame : frames) out.push_back(forward.update(frame));
  if (out.empty()) return out;
  const int n = graph.size();
  const double floor = parameters.floor;
  StateScratch scratch(n);
  // β_t(i) = Σ_j T'(i, j) L_{t+1}(j) β_{t+1}(j), with β kept as background + listed values like a
  // belief (its scale is arbitrary: it is divided by its largest value each step).
  Belief beta{n, 1.0, {}};
  for (std::size_t t = out.size() - 1; t-- > 0;) {
    const Emission e = emission_of(frames[t + 1], parameters.temperature);
    // w = L ⊙ β, as its background w0 and deviations w_j - w0 on β's listed states and the candidates.
    for (const auto& [j, v] : beta.listed) scratch.set(j, v);
    for (const auto& [j, f] : e.factors) scratch.touch(j);
    const double w0 = e.other * beta.background;
    std::vector<std::pair<int, double>> deviations;
    for (const int j : scratch.touched()) deviations.emplace_back(j, scratch.value_or(j, beta.background));
    scratch.clear();
    for (const auto& [j, f] : e.factors) scratch.set(j, f);
    double total_deviation = 0;
    for (auto& [j, w] : deviations) {
      w = w * scratch.value_or(j, e.other) - w0;
      total_deviation += w;
    }
    scratch.clear();
    // T is symmetric: the states i with T(i, j) > 0 are those j moves to.
    for (const auto& [j, d] : deviations)
      for (const Transition& tr : graph.from(j)) scratch.add(tr.state, tr.probability * d);
    const double background = w0 + floor / n * total_deviation;
    std::vector<std::pair<int, double>> listed;
    double largest = background;
    for (const int i : scratch.touched()) {
      listed.emplace_back(i, background + (1 - floor) * scratch.sum(i));
      largest = std::max(largest, listed.back().second);
    }
    scratch.clear();
    prune(listed, parameters.max_states);
    for (auto& [i, v] : listed) v /= largest;
    beta = {n, background / largest, std::move(listed)};

    // γ_t = α_t ⊙ β_t, normalized.
    const Belief& alpha = out[t];
    for (const auto& [i, a] : alpha.listed) scratch.set(i, a);
    for (const auto& [i, v] : beta.listed) scratch.touch(i);
    std::vector<std::pair<int, double>> gamma;
    for (const int i : scratch.touched()) gamma.emplace_back(i, scratch.value_or(i, alpha.background));
    scratch.clear();
    for (const auto& [i, v] : beta.listed) scratch.set(i, v);
    for (auto& [i, g] : gamma) g *= scratch.value_or(i, beta.background);
    scratch.clear();
    Belief smoothed{n, 0, {}};
    normalize(smoothed, std::move(gamma), alpha.background * beta.background);
    out[t] = std::move(smoothed);
  }
  return out;
}

}  // namespace fmloc
