#include "localize/method_rankings.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>

#include "fmloc/error.hpp"
#include "io/parallel.hpp"

namespace fmloc {

std::string_view method_name(Method method) {
  switch (method) {
    case Method::Semantic: return "semantic";
    case Method::Local: return "local";
    case Method::Joint: return "joint";
    case Method::ClipGlobal: return "clip-global";
  }
  return "?";
}

Method parse_method(std::string_view text, std::string_view flag) {
  for (const Method m : kMethods)
    if (text == method_name(m)) return m;
  throw Error(fmt::format("{} expects semantic, local, joint or clip-global, not '{}'", flag, text));
}

bool needs_local_scores(Method method) { return method == Method::Local || method == Method::Joint; }

MethodRanker::MethodRanker(const LoadedMap& map, const MapMatcher& matcher, std::span<const FrameDescription> queries,
                           std::span<const std::vector<float>> query_rooms, const LocalScores* local_scores,
                           RankingOptions options, std::function<void(int, int)> on_progress)
    : map_(map),
      matcher_(matcher),
      queries_(queries),
      query_rooms_(query_rooms),
      local_scores_(local_scores),
      options_(options),
      on_progress_(std::move(on_progress)) {}

const std::vector<std::vector<JointCandidate>>& MethodRanker::candidates() {
  if (candidates_) return *candidates_;
  const int count = static_cast<int>(queries_.size());
  const int references = static_cast<int>(map_.frames.size());
  std::vector<std::vector<JointCandidate>> all(count);
  std::atomic<int> done = 0;
  std::mutex progress;
  parallel_for(count, [&](int i) {
    std::vector<int> pool;
    if (local_scores_->covers_every_reference()) {
      for (int r = 0; r < references; ++r) pool.push_back(r);
    } else {
      for (const Match& m : matcher_.top(queries_[i], query_rooms_[i], options_.local_candidates))
        pool.push_back(m.reference);
      for (const auto& [r, cosine] : matcher_.global_top(queries_[i], options_.local_candidates)) pool.push_back(r);
      std::ranges::sort(pool);
      pool.erase(std::unique(pool.begin(), pool.end()), pool.end());
    }
    const MapMatcher::PreparedQuery query = matcher_.prepare(queries_[i], query_rooms_[i]);
    for (const int r : pool) all[i].push_back({r, matcher_.similarity(query, r).total, local_scores_->score(i, r)});
    const int finished = ++done;
    if (on_progress_) {
      const std::lock_guard lock(progress);
      on_progress_(finished, count);
    }
  });
  candidates_ = std::move(all);
  return *candidates_;
}

double MethodRanker::local_max() { return best_local_max(candidates(), options_.prior_local_max); }

Ranking MethodRanker::finish(Ranking ranking) const {
  if (!ranking.empty() && ranking.front().score < options_.min_score) ranking.clear();
  if (ranking.size() > static_cast<std::size_t>(options_.top_n)) ranking.resize(options_.top_n);
  return ranking;
}

std::vector<Ranking> MethodRanker::rank(Method method) {
  if (needs_local_scores(method) && !local_scores_)
    throw Error(fmt::format("{} matching needs local scores: local features in the map or --local-scores",
                            method_name(method)));
  std::vector<Ranking> rankings(queries_.size());
  if (method == Method::Local || method == Method::Joint) {
    const auto ranked = method == Method::Local ? local_rankings(candidates())
                                                : joint_rankings(candidates(), options_.normalization,
                                                                 options_.prior_local_max);
    for (std::size_t i = 0; i < ranked.size(); ++i) {
      Ranking ranking;
      const MapMatcher::PreparedQuery query = matcher_.prepare(queries_[i], query_rooms_[i]);
      for (const RankedCandidate& c : ranked[i]) {
        if (ranking.size() == static_cast<std::size_t>(options_.top_n)) break;
        ranking.push_back({c.candidate.reference, c.score, matcher_.similarity(query, c.candidate.reference)});
      }
      rankings[i] = finish(std::move(ranking));
    }
  } else {
    for (std::size_t i = 0; i < queries_.size(); ++i) {
      Ranking ranking;
      if (method == Method::Semantic) {
        for (const Match& m : matcher_.top(queries_[i], query_rooms_[i], options_.top_n))
          ranking.push_back({m.reference, m.score.total, m.score});
      } else {
        const MapMatcher::PreparedQuery query = matcher_.prepare(queries_[i], query_rooms_[i]);
        for (const auto& [r, cosine] : matcher_.global_top(queries_[i], options_.top_n))
          ranking.push_back({r, cosine, matcher_.similarity(query, r)});
      }
      rankings[i] = finish(std::move(ranking));
    }
  }
  return rankings;
}

}  // namespace fmloc
