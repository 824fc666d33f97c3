#include "match/joint_rule.hpp"

#include <algorithm>

namespace fmloc {
namespace {

bool semantic_before(const JointCandidate& a, const JointCandidate& b) {
  if (a.semantic != b.semantic) return a.semantic > b.semantic;
  if (a.local != b.local) return a.local > b.local;
  return a.reference < b.reference;
}

bool local_before(const JointCandidate& a, const JointCandidate& b) {
  if (a.local_choice != b.local_choice) return a.local_choice;
  if (a.scored != b.scored) return a.scored;
  if (a.local != b.local) return a.local > b.local;
  if (a.semantic != b.semantic) return a.semantic > b.semantic;
  return a.reference < b.reference;
}

// Every query's normalizer: the maximum best-match local score over the trajectory, or over the
// queries up to it.
std::vector<double> normalizers(std::span<const std::vector<JointCandidate>> queries,
                                LocalNormalization normalization, double prior_max) {
  std::vector<double> running(queries.size(), 0.0);
  double max = prior_max;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    if (!queries[i].empty()) max = std::max(max, local_best(queries[i]).local);
    running[i] = max;
  }
  if (normalization == LocalNormalization::Trajectory) std::ranges::fill(running, max);
  return running;
}

}  // namespace

const JointCandidate& semantic_best(std::span<const JointCandidate> candidates) {
  return *std::ranges::min_element(candidates, semantic_before);
}

const JointCandidate& local_best(std::span<const JointCandidate> candidates) {
  return *std::ranges::min_element(candidates, local_before);
}

std::vector<std::vector<RankedCandidate>> local_rankings(std::span<const std::vector<JointCandidate>> queries) {
  std::vector<std::vector<RankedCandidate>> rankings;
  for (std::vector<JointCandidate> candidates : queries) {
    std::ranges::sort(candidates, local_before);
    std::vector<RankedCandidate>& ranking = rankings.emplace_back();
    for (const JointCandidate& c : candidates)
      if (c.scored) ranking.push_back({c, c.local});
  }
  return rankings;
}

double best_local_max(std::span<const std::vector<JointCandidate>> queries, double prior_max) {
  const std::vector<double> running = normalizers(queries, LocalNormalization::Online, prior_max);
  return running.empty() ? prior_max : running.back();
}

std::vector<std::vector<RankedCandidate>> joint_rankings(std::span<const std::vector<JointCandidate>> queries,
                                                         LocalNormalization normalization, double prior_max) {
  const std::vector<double> max = normalizers(queries, normalization, prior_max);
  std::vector<std::vector<RankedCandidate>> rankings;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    std::vector<RankedCandidate>& ranking = rankings.emplace_back();
    if (queries[i].empty()) continue;
    const auto joint = [&](const JointCandidate& c) { return c.semantic + (max[i] > 0 ? c.local / max[i] : 0.0); };
    const JointCandidate& s = semantic_best(queries[i]);
    const JointCandidate& p = local_best(queries[i]);
    const int chosen = joint(s) > joint(p) ? s.reference : p.reference;
    std::vector<JointCandidate> others;
    for (const JointCandidate& c : queries[i]) {
      if (c.reference == chosen)
        ranking.push_back({c, joint(c)});
      else
        others.push_back(c);
    }
    std::ranges::sort(others, [&](const JointCandidate& a, const JointCandidate& b) {
      const double ja = joint(a), jb = joint(b);
      return ja != jb ? ja > jb : semantic_before(a, b);
    });
    for (const JointCandidate& c : others) ranking.push_back({c, joint(c)});
  }
  return rankings;
}

}  // namespace fmloc
