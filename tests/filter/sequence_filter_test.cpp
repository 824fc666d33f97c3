// The sequence filter (filter/): its transitions from the map's geometry, and the forward filter
// and smoother on hand-computed three-state cases, against a dense HMM and at scale.
#include "filter/sequence_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "filter/transitions.hpp"
#include "fmloc/core.hpp"
#include "sim/synthetic_world.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

// T = [[1/2, 1/2, 0], [1/2, 1/4, 1/4], [0, 1/4, 3/4]]: symmetric and doubly stochastic already, so
// balancing keeps it.
TransitionGraph three_states() {
  const TransitionGraph::Weight weights[] = {{0, 0, 0.5}, {0, 1, 0.5}, {1, 1, 0.25}, {1, 2, 0.25}, {2, 2, 0.75}};
  return TransitionGraph::of_weights(3, weights);
}

// With τ = 1 / ln 2 a likelihood exp(score / τ) is 2^score.
const double kBinaryTemperature = 1 / std::numbers::ln2;

std::vector<RankedReference> scores(std::initializer_list<std::pair<int, double>> candidates) {
  std::vector<RankedReference> out;
  for (const auto& [state, score] : candidates) out.push_back({state, score, {}});
  return out;
}

std::vector<double> dense(const Belief& belief) {
  std::vector<double> p(belief.states, belief.background);
  for (const auto& [state, probability] : belief.listed) p[state] = probability;
  return p;
}

void expect_probabilities(const Belief& belief, const std::vector<double>& expected) {
  const std::vector<double> p = dense(belief);
  ASSERT_EQ(p.size(), expected.size());
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(p[i], expected[i], 1e-12) << "state " << i;
}

TEST(TransitionGraph, KeepsABalancedMatrix) {
  const TransitionGraph graph = three_states();
  ASSERT_EQ(graph.size(), 3);
  const auto row = graph.from(1);
  ASSERT_EQ(row.size(), 3u);
  EXPECT_NEAR(row[0].probability, 0.5, 1e-12);
  EXPECT_NEAR(row[1].probability, 0.25, 1e-12);
  EXPECT_NEAR(row[2].probability, 0.25, 1e-12);
  EXPECT_EQ(graph.from(0).size(), 2u);  // 0 never moves to 2 directly
}

// Forward with no floor: frame 0 scores state 0 with 1 and state 1 with 0 (state 2, no candidate,
// takes the lowest candidate score, 0): the uniform prior times (1, 1/2, 1/2) gives (1/2, 1/4,
// 1/4). Predicted: T (1/2, 1/4, 1/4) = (3/8, 3/8, 1/4). Frame 1 scores state 2 with 2 and state
// 1 with 1 (state 0 takes 1): likelihoods (1/2, 1/2, 1) give (3/16, 3/16, 1/4) / (5/8) =
// (0.3, 0.3, 0.4).
TEST(SequenceFilter, ForwardOnThreeStates) {
  const TransitionGraph graph = three_states();
  ForwardFilter filter(graph, {.temperature = kBinaryTemperature, .floor = 0});
  expect_probabilities(filter.update(scores({{0, 1}, {1, 0}})), {0.5, 0.25, 0.25});
  expect_probabilities(filter.update(scores({{2, 2}, {1, 1}})), {0.3, 0.3, 0.4});
  const auto best = filter.belief().most_probable(2);
  ASSERT_EQ(best.size(), 2u);
  EXPECT_EQ(best[0].first, 2);
  EXPECT_EQ(best[1].first, 0);  // 0 and 1 tie: the lower state first
}

// The floor ε = 0.3 makes the prediction 0.7 T x + 0.1: (0.3625, 0.3625, 0.275) from the first
// frame's (1/2, 1/4, 1/4); times (1/2, 1/2, 1) that is (0.18125, 0.18125, 0.275) / 0.6375.
TEST(SequenceFilter, FloorOnThreeStates) {
  const TransitionGraph graph = three_states();
  ForwardFilter filter(graph, {.temperature = kBinaryTemperature, .floor = 0.3});
  expect_probabilities(filter.update(scores({{0, 1}, {1, 0}})), {0.5, 0.25, 0.25});  // no prediction before frame 0
  expect_probabilities(filter.update(scores({{2, 2}, {1, 1}})),
                       {0.18125 / 0.6375, 0.18125 / 0.6375, 0.275 / 0.6375});
  // A frame without candidates tells nothing: the prediction alone.
  const std::vector<double> before = dense(filter.belief());
  const double b0 = before[0], b1 = before[1], b2 = before[2];
  expect_probabilities(filter.update({}), {0.7 * (0.5 * b0 + 0.5 * b1) + 0.1, 0.7 * (0.5 * b0 + 0.25 * b1 + 0.25 * b2) + 0.1,
                                           0.7 * (0.25 * b1 + 0.75 * b2) + 0.1});
}

// Without the floor, state 2 cannot follow state 0 directly: evidence for 2 alone right after a
// frame certain of 0 gives 2 nothing; the floor lets it through.
TEST(SequenceFilter, FloorLetsTheBeliefJumpWhereTransitionsCannot) {
  const TransitionGraph::Weight weights[] = {{0, 0, 1}, {1, 1, 1}, {2, 2, 1}};  // nobody moves
  const TransitionGraph graph = TransitionGraph::of_weights(3, weights);
  for (const double floor : {0.0, 0.3}) {
    ForwardFilter filter(graph, {.temperature = 1, .floor = floor});
    filter.update(scores({{0, 0}, {1, -800}, {2, -800}}));  // exp(-800) underflows: certain of 0
    const std::vector<double> p = dense(filter.update(scores({{2, 0}, {0, -2}, {1, -2}})));
    if (floor == 0) {
      EXPECT_EQ(p[2], 0) << "no way from 0 to 2";
    } else {
      // Predicted (0.8, 0.1, 0.1), likelihoods (e^-2, e^-2, 1).
      const double e = std::exp(-2.0), total = 0.8 * e + 0.1 * e + 0.1;
      EXPECT_NEAR(p[2], 0.1 / total, 1e-12);
      EXPECT_NEAR(p[0], 0.8 * e / total, 1e-12);
    }
  }
}

// Smoothing the two frames of ForwardOnThreeStates: β_1 = 1, β_0 = T (1/2, 1/2, 1) =
// (1/2, 5/8, 7/8), γ_0 ∝ (1/2, 1/4, 1/4) ⊙ β_0 = (1/4, 5/32, 7/32) → (0.4, 0.25, 0.35); the last
// frame keeps its forward posterior.
TEST(SequenceFilter, SmoothingOnThreeStates) {
  const TransitionGraph graph = three_states();
  const std::vector<std::vector<RankedReference>> frames = {scores({{0, 1}, {1, 0}}), scores({{2, 2}, {1, 1}})};
  const std::vector<Belief> smoothed = smooth(graph, {.temperature = kBinaryTemperature, .floor = 0}, frames);
  ASSERT_EQ(smoothed.size(), 2u);
  expect_probabilities(smoothed[0], {0.4, 0.25, 0.35});
  expect_probabilities(smoothed[1], {0.3, 0.3, 0.4});
}

// The textbook HMM, dense, for comparison: forward and forward-backward with T' = (1 - ε) T + ε / N.
struct DenseHmm {
  std::vector<std::vector<double>> t;  // t[i][j]
  double floor;
  double temperature;

  std::vector<double> likelihoods(const std::vector<RankedReference>& candidates) const {
    double lowest = candidates.empty() ? 0 : candidates[0].score;
    for (const RankedReference& c : candidates) lowest = std::min(lowest, c.score);
    std::vector<double> l(t.size(), std::exp(lowest / temperature));
    for (const RankedReference& c : candidates) l[c.reference] = std::exp(c.score / temperature);
    return l;
  }
  std::vector<double> step(const std::vector<double>& x) const {  // T'^T x
    const std::size_t n = t.size();
    std::vector<double> y(n, 0);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j) y[j] += ((1 - floor) * t[i][j] + floor / n) * x[i];
    return y;
  }
  static void normalize(std::vector<double>& p) {
    double s = 0;
    for (double v : p) s += v;
    for (double& v : p) v /= s;
  }
  std::vector<std::vector<double>> forward(const std::vector<std::vector<RankedReference>>& frames) const {
    std::vector<std::vector<double>> out;
    std::vector<double> p(t.size(), 1.0 / t.size());
    for (std::size_t f = 0; f < frames.size(); ++f) {
      if (f > 0) p = step(p);
      const std::vector<double> l = likelihoods(frames[f]);
      for (std::size_t i = 0; i < p.size(); ++i) p[i] *= l[i];
      normalize(p);
      out.push_back(p);
    }
    return out;
  }
  std::vector<std::vector<double>> smoothed(const std::vector<std::vector<RankedReference>>& frames) const {
    std::vector<std::vector<double>> out = forward(frames);
    const std::size_t n = t.size();
    std::vector<double> beta(n, 1.0);
    for (std::size_t f = frames.size() - 1; f-- > 0;) {
      const std::vector<double> l = likelihoods(frames[f + 1]);
      std::vector<double> next(n, 0);
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) next[i] += ((1 - floor) * t[i][j] + floor / n) * l[j] * beta[j];
      normalize(next);
      beta = next;
      for (std::size_t i = 0; i < n; ++i) out[f][i] *= beta[i];
      normalize(out[f]);
    }
    return out;
  }
};

// Random places in a 30 m square (two rooms), random evidence on random candidate sets.
struct RandomCase {
  TransitionGraph graph;
  std::vector<std::vector<RankedReference>> frames;
};

std::vector<ReferencePlace> random_places(int states, std::mt19937& random) {
  std::uniform_real_distribution<double> coordinate(0, 30);
  std::vector<ReferencePlace> places;
  for (int i = 0; i < states; ++i) {
    const double x = coordinate(random);
    places.push_back({std::array<double, 3>{x, coordinate(random), 0}, x < 15 ? "west" : "east"});
  }
  return places;
}

RandomCase random_case(int states, int frame_count, int candidates, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> score(0, 3);
  RandomCase c{TransitionGraph::of_places(random_places(states, random), 1.0), {}};
  for (int f = 0; f < frame_count; ++f) {
    std::vector<RankedReference> frame;
    std::vector<int> chosen(states);
    for (int i = 0; i < states; ++i) chosen[i] = i;
    std::shuffle(chosen.begin(), chosen.end(), random);
    for (int k = 0; k < candidates; ++k) frame.push_back({chosen[k], score(random), {}});
    c.frames.push_back(std::move(frame));
  }
  return c;
}

DenseHmm dense_of(const TransitionGraph& graph, const FilterParameters& p) {
  DenseHmm hmm{std::vector<std::vector<double>>(graph.size(), std::vector<double>(graph.size(), 0)), p.floor, p.temperature};
  for (int i = 0; i < graph.size(); ++i)
    for (const Transition& t : graph.from(i)) hmm.t[i][t.state] = t.probability;
  return hmm;
}

// While nothing is pruned the sparse belief (listed states and a background) is the HMM exactly,
// although only candidates and their neighbours are listed in the first frames.
TEST(SequenceFilter, IsTheDenseHmmWhileNothingIsPruned) {
  const RandomCase c = random_case(300, 12, 10, 5);
  const FilterParameters parameters{.temperature = 0.7, .floor = 0.01};
  const DenseHmm hmm = dense_of(c.graph, parameters);
  const auto expected_forward = hmm.forward(c.frames);
  const auto expected_smoothed = hmm.smoothed(c.frames);
  ForwardFilter filter(c.graph, parameters);
  const std::vector<Belief> smoothed = smooth(c.graph, parameters, c.frames);
  for (std::size_t f = 0; f < c.frames.size(); ++f) {
    const std::vector<double> forward = dense(filter.update(c.frames[f])), backward = dense(smoothed[f]);
    for (int i = 0; i < c.graph.size(); ++i) {
      ASSERT_NEAR(forward[i], expected_forward[f][i], 1e-9 * expected_forward[f][i] + 1e-15) << f << " " << i;
      ASSERT_NEAR(backward[i], expected_smoothed[f][i], 1e-9 * expected_smoothed[f][i] + 1e-15) << f << " " << i;
    }
  }
  EXPECT_LT(filter.belief().listed.size(), 300u + 1);
}

// A robot walking 0.7 m per frame through the places of a random case: each frame scores the 10
// places nearest to it highest (2 to 3) and 20 random places lower (0 to 2.5).
RandomCase walking_case(int states, int frame_count, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> high(2, 3), low(0, 2.5);
  const std::vector<ReferencePlace> places = random_places(states, random);
  RandomCase c{TransitionGraph::of_places(places, 1.0), {}};
  for (int f = 0; f < frame_count; ++f) {
    const std::array<double, 3> at{3 + 0.7 * f, 10 + 5 * std::sin(0.1 * f), 0};
    std::vector<std::pair<double, int>> by_distance;
    for (int i = 0; i < states; ++i)
      by_distance.emplace_back(std::hypot((*places[i].position)[0] - at[0], (*places[i].position)[1] - at[1]), i);
    std::ranges::sort(by_distance);
    std::vector<RankedReference> frame;
    std::vector<bool> chosen(states, false);
    for (int k = 0; k < 10; ++k) {
      frame.push_back({by_distance[k].second, high(random), {}});
      chosen[by_distance[k].second] = true;
    }
    std::uniform_int_distribution<int> any(0, states - 1);
    while (frame.size() < 30) {
      const int s = any(random);
      if (chosen[s]) continue;
      chosen[s] = true;
      frame.push_back({s, low(random), {}});
    }
    c.frames.push_back(std::move(frame));
  }
  return c;
}

// Kept to fewer states than the map has, the filter still picks the states the exact one picks.
TEST(SequenceFilter, PruningKeepsTheMostProbableStates) {
  const RandomCase c = walking_case(2000, 40, 9);
  const FilterParameters exact{.temperature = 0.5}, pruned{.temperature = 0.5, .max_states = 200};
  ForwardFilter a(c.graph, exact), b(c.graph, pruned);
  int same = 0;
  for (const auto& frame : c.frames) {
    const int best_exact = a.update(frame).most_probable(1)[0].first;
    const Belief& kept = b.update(frame);
    EXPECT_LE(kept.listed.size(), 200u);
    same += kept.most_probable(1)[0].first == best_exact;
    double total = kept.background * (kept.states - kept.listed.size());
    for (const auto& [s, p] : kept.listed) total += p;
    EXPECT_NEAR(total, 1, 1e-9);
  }
  std::printf("[pruning] 200 of 2000 states kept: the same best state in %d of %zu frames\n", same, c.frames.size());
  EXPECT_GE(same, static_cast<int>(c.frames.size()) * 9 / 10);
}

TEST(TransitionGraph, IsDoublyStochasticAndFollowsTheRooms) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  std::vector<ReferencePlace> places;
  for (const SimFrame& f : world.reference_run()) places.push_back({f.t, f.room});
  const TransitionGraph graph = TransitionGraph::of_places(places, 1.0);
  std::vector<double> columns(graph.size(), 0);
  for (int i = 0; i < graph.size(); ++i) {
    double row = 0;
    EXPECT_LE(graph.from(i).size(), 2u * kTransitionNeighbours + 1);
    for (const Transition& t : graph.from(i)) {
      row += t.probability;
      columns[t.state] += t.probability;
      const SimFrame &a = world.reference_run()[i], &b = world.reference_run()[t.state];
      EXPECT_LE(std::hypot(a.t[0] - b.t[0], a.t[1] - b.t[1]), kTransitionRadius + 1e-9);
      // The kitchen and the conference room share a wall but no door: no reference of one lies
      // within 1.5 m of the other's, so the rooms do not connect, although some lie 3 m apart.
      EXPECT_FALSE((a.room == "kitchen" && b.room == "conference room") || (b.room == "kitchen" && a.room == "conference room"));
    }
    EXPECT_NEAR(row, 1, 1e-9);
  }
  for (const double c : columns) EXPECT_NEAR(c, 1, 1e-9);
  const std::vector<std::pair<std::string, std::string>> links = {
      {"conference room", "hallway"}, {"hallway", "kitchen"}, {"hallway", "office"}};
  EXPECT_EQ(graph.room_links(), links);
}

TEST(TransitionGraph, FollowsTheMapsOrderWithoutPoses) {
  std::vector<ReferencePlace> places(10);
  const TransitionGraph graph = TransitionGraph::of_places(places, 1.0);
  EXPECT_EQ(graph.from(0).size(), 4u);  // itself and the next three (3 sigma)
  EXPECT_EQ(graph.from(5).size(), 7u);
  EXPECT_GT(graph.from(5)[3].probability, graph.from(5)[4].probability);  // itself, then one step away
  EXPECT_NE(test::error_of([&] { TransitionGraph::of_places(places, 0); }).find("positive"), std::string::npos);
  EXPECT_NE(test::error_of([&] { TransitionGraph::of_places(places, NAN); }).find("positive"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
