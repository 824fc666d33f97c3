#include "localize/method_rankings.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>

#include "fmloc/core.hpp"
#include "io/parallel.hpp"
#include "io/names.hpp"

namespace fmloc {
namespace {

Ranking finish(Ranking ranking, const RankingOptions& options) {
  if (!ranking.empty() && ranking.front().score < options.min_score) ranking.clear();
  if (ranking.size() > static_cast<std::size_t>(options.top_n)) ranking.resize(options.top_n);
  return ranking;
}

}  // namespace

std::string_view match_mode_name(MatchMode method) {
  switch (method) {
    case MatchMode::Semantic: return "semantic";
    case MatchMode::Local: return "local";
    case MatchMode::Joint: return "joint";
    case MatchMode::ClipGlobal: return "clip-global";
    case MatchMode::NetVlad: return "netvlad";
    case MatchMode::PatchNetVlad: return "patchnetvlad";
  }
  return "?";
}

MatchMode parse_match_mode(std::string_view name) {
  return parse_name(name, {MatchMode::Semantic, MatchMode::Local, MatchMode::Joint, MatchMode::ClipGlobal, MatchMode::NetVlad,
                     MatchMode::PatchNetVlad},
                    match_mode_name, "match mode");
}

bool needs_local_scores(MatchMode method) { return method == MatchMode::Local || method == MatchMode::Joint; }

bool needs_netvlad(MatchMode method) { return method == MatchMode::NetVlad || method == MatchMode::PatchNetVlad; }

std::vector<Ranking> netvlad_rankings(MatchMode method, const MapMatcher& matcher,
                                      std::span<const FrameDescription> queries,
                                      std::span<const std::vector<float>> query_rooms,
                                      std::span<const PatchNetVladQueryMatch> retrieved, const RankingOptions& options) {
  if (retrieved.size() != queries.size())
    throw Error(fmt::format("{} matching needs the map's NetVLAD descriptors (fmloc map build --netvlad)",
                            match_mode_name(method)));
  std::vector<Ranking> rankings(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const PatchNetVladQueryMatch& m = retrieved[i];
    const MapMatcher::PreparedQuery query = matcher.prepare(queries[i], query_rooms[i]);
    Ranking ranking;
    const auto add = [&](int reference, double score) {
      ranking.push_back({reference, score, matcher.similarity(query, reference)});
    };
    if (method == MatchMode::NetVlad) {
      for (std::size_t k = 0; k < m.netvlad.size() && k < static_cast<std::size_t>(options.top_n); ++k)
        add(m.netvlad[k], 1.0 - 0.5 * static_cast<double>(m.netvlad_l2sq[k]));
    } else {
      for (const int position : patchnetvlad_order(m.scores)) {
        if (ranking.size() == static_cast<std::size_t>(options.top_n)) break;
        add(m.netvlad[position], -m.scores[position].normalized);
      }
    }
    rankings[i] = finish(std::move(ranking), options);
  }
  return rankings;
}

std::vector<std::vector<JointCandidate>> joint_candidates(const MapMatcher& matcher,
                                                          std::span<const FrameDescription> queries,
                                                          std::span<const std::vector<float>> query_rooms,
                                                          const LocalScores& scores, int local_candidates,
                                                          const std::function<void(int, int)>& on_progress) {
  const int count = static_cast<int>(queries.size());
  std::vector<std::vector<JointCandidate>> all(count);
  std::atomic<int> done = 0;
  std::mutex progress;
  parallel_for(count, [&](int i) {
    std::vector<int> pool;
    if (scores.covers_every_reference()) {
      for (int r = 0; r < matcher.size(); ++r) pool.push_back(r);
    } else {
      for (const Match& m : matcher.top(queries[i], query_rooms[i], local_candidates)) pool.push_back(m.reference);
      for (const auto& [r, cosine] : matcher.global_top(queries[i], local_candidates)) pool.push_back(r);
      std::ranges::copy(scores.listed(i), std::back_inserter(pool));
      std::ranges::sort(pool);
      pool.erase(std::unique(pool.begin(), pool.end()), pool.end());
    }
    const MapMatcher::PreparedQuery query = matcher.prepare(queries[i], query_rooms[i]);
    for (const int r : pool)
      all[i].push_back(
          {r, matcher.similarity(query, r).total, scores.score(i, r), scores.scored(i, r), r == scores.chosen(i)});
    const int finished = ++done;
    if (on_progress) {
      const std::lock_guard lock(progress);
      on_progress(finished, count);
    }
  });
  return all;
}

std::vector<Ranking> rank_queries(MatchMode method, const MapMatcher& matcher, std::span<const FrameDescription> queries,
                                  std::span<const std::vector<float>> query_rooms,
                                  std::span<const std::vector<JointCandidate>> candidates, const RankingOptions& options,
                                  LocalNormalization normalization, double prior_local_max) {
  if (needs_local_scores(method) && candidates.size() != queries.size())
    throw Error(fmt::format("{} matching needs local scores: local features in the map or LocalizerOptions::local_scores",
                            match_mode_name(method)));
  std::vector<Ranking> rankings(queries.size());
  if (needs_local_scores(method)) {
    const auto ranked = method == MatchMode::Local ? local_rankings(candidates)
                                                : joint_rankings(candidates, normalization, prior_local_max);
    for (std::size_t i = 0; i < ranked.size(); ++i) {
      Ranking ranking;
      const MapMatcher::PreparedQuery query = matcher.prepare(queries[i], query_rooms[i]);
      for (const RankedCandidate& c : ranked[i]) {
        if (ranking.size() == static_cast<std::size_t>(options.top_n)) break;
        ranking.push_back({c.candidate.reference, c.score, matcher.similarity(query, c.candidate.reference)});
      }
      rankings[i] = finish(std::move(ranking), options);
    }
    return rankings;
  }
  for (std::size_t i = 0; i < queries.size(); ++i) {
    Ranking ranking;
    if (method == MatchMode::Semantic) {
      for (const Match& m : matcher.top(queries[i], query_rooms[i], options.top_n))
        ranking.push_back({m.reference, m.score.total, m.score});
    } else {
      const MapMatcher::PreparedQuery query = matcher.prepare(queries[i], query_rooms[i]);
      for (const auto& [r, cosine] : matcher.global_top(queries[i], options.top_n))
        ranking.push_back({r, cosine, matcher.similarity(query, r)});
    }
    rankings[i] = finish(std::move(ranking), options);
  }
  return rankings;
}

}  // namespace fmloc
