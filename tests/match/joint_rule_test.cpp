// The joint rule of section IV-D on cases computed by hand.
#include "match/joint_rule.hpp"

#include <gtest/gtest.h>

#include "patchnetvlad/match.hpp"

namespace fmloc {
namespace {

std::vector<int> references(const std::vector<RankedCandidate>& ranking) {
  std::vector<int> out;
  for (const RankedCandidate& r : ranking) out.push_back(r.candidate.reference);
  return out;
}

// Query 0: I_s = 0 (S_sem 1.5, S_pat 10), I_p = 1 (S_sem 1.0, S_pat 40).
// Query 1: I_s = I_p = 2 (S_sem 2.0, S_pat 80).
const std::vector<std::vector<JointCandidate>> kTrajectory = {
    {{0, 1.5, 10}, {1, 1.0, 40}, {4, 0.2, 0}},
    {{2, 2.0, 80}, {3, 1.9, 20}},
};

TEST(JointRule, NormalizesByTheBestLocalMatchOverTheWholeTrajectory) {
  // max_j S_pat(j, p_j) = max(40, 80) = 80. Query 0: I_s scores 1.5 + 10/80 = 1.625, I_p
  // 1.0 + 40/80 = 1.5, so I_s wins.
  const auto rankings = joint_rankings(kTrajectory, LocalNormalization::Trajectory);
  ASSERT_EQ(rankings.size(), 2u);
  EXPECT_EQ(references(rankings[0]), (std::vector<int>{0, 1, 4}));
  EXPECT_DOUBLE_EQ(rankings[0][0].score, 1.625);
  EXPECT_DOUBLE_EQ(rankings[0][1].score, 1.5);
  EXPECT_DOUBLE_EQ(rankings[0][2].score, 0.2);
  EXPECT_EQ(references(rankings[1]), (std::vector<int>{2, 3}));
  EXPECT_DOUBLE_EQ(rankings[1][0].score, 3.0);
  EXPECT_DOUBLE_EQ(rankings[1][1].score, 1.9 + 0.25);
}

TEST(JointRule, OnlineNormalizesByTheRunningMaximum) {
  // Query 0 has seen only itself: the maximum is 40, so I_s scores 1.5 + 0.25 = 1.75 and I_p
  // 1.0 + 1 = 2.0: I_p wins. Query 1 then divides by 80 as before.
  const auto rankings = joint_rankings(kTrajectory, LocalNormalization::Online);
  EXPECT_EQ(references(rankings[0]), (std::vector<int>{1, 0, 4}));
  EXPECT_DOUBLE_EQ(rankings[0][0].score, 2.0);
  EXPECT_DOUBLE_EQ(rankings[0][1].score, 1.75);
  EXPECT_EQ(references(rankings[1]), (std::vector<int>{2, 3}));
  // A later query with a higher best match does not change an earlier decision online.
  auto longer = kTrajectory;
  longer.push_back({{5, 0.1, 400}});
  EXPECT_EQ(references(joint_rankings(longer, LocalNormalization::Online)[0]), (std::vector<int>{1, 0, 4}));
  // ... but does over the whole trajectory: with max 400, I_s = 1.525 beats I_p = 1.1.
  EXPECT_EQ(references(joint_rankings(longer, LocalNormalization::Trajectory)[0]), (std::vector<int>{0, 1, 4}));
}

TEST(JointRule, APriorMaximumContinuesATrajectoryLocalizedPieceByPiece) {
  // Query 0 alone, after queries whose best local match reached 80: the trajectory decision.
  const std::vector<std::vector<JointCandidate>> first = {kTrajectory[0]};
  EXPECT_EQ(references(joint_rankings(first, LocalNormalization::Online, 80)[0]), (std::vector<int>{0, 1, 4}));
  EXPECT_EQ(references(joint_rankings(first, LocalNormalization::Online, 0)[0]), (std::vector<int>{1, 0, 4}));
  EXPECT_DOUBLE_EQ(best_local_max(first, 0), 40);
  EXPECT_DOUBLE_EQ(best_local_max(first, 80), 80);
  EXPECT_DOUBLE_EQ(best_local_max(kTrajectory), 80);
}

TEST(JointRule, AnEqualSumGoesToTheLocalMatch) {
  // I_s: 1.0 + 0/100; I_p: 0.5 + 50/100 = 1.0. Only a strictly greater sum keeps I_s.
  const std::vector<std::vector<JointCandidate>> queries = {{{0, 1.0, 0}, {1, 0.5, 50}}, {{2, 0.0, 100}}};
  EXPECT_EQ(joint_rankings(queries, LocalNormalization::Trajectory)[0][0].candidate.reference, 1);
}

TEST(JointRule, WithoutAnyLocalScoreTheSemanticMatchWins) {
  const std::vector<std::vector<JointCandidate>> queries = {{{0, 0.4, 0}, {1, 0.9, 0}, {2, 0.9, 0}}};
  const auto rankings = joint_rankings(queries, LocalNormalization::Trajectory);
  EXPECT_EQ(references(rankings[0]), (std::vector<int>{1, 2, 0}));  // equal S_sem: the lower reference
  EXPECT_DOUBLE_EQ(rankings[0][0].score, 0.9);
}

TEST(JointRule, AQueryWithoutCandidatesIsUnknownAndLeavesTheMaximumAlone) {
  const std::vector<std::vector<JointCandidate>> queries = {{}, {{0, 1.0, 5}, {1, 0.0, 10}}};
  const auto rankings = joint_rankings(queries, LocalNormalization::Online);
  EXPECT_TRUE(rankings[0].empty());
  // max 10: I_s = 1.0 + 0.5 beats I_p = 0.0 + 1.0.
  EXPECT_EQ(references(rankings[1]), (std::vector<int>{0, 1}));
}

TEST(JointRule, BestMatchesBreakTiesByTheOtherScoreThenTheReference) {
  const std::vector<JointCandidate> candidates = {{3, 1.0, 5}, {1, 1.0, 7}, {2, 0.5, 7}, {0, 1.0, 7}};
  EXPECT_EQ(semantic_best(candidates).reference, 0);  // S_sem 1.0 and S_pat 7: references 0 and 1
  EXPECT_EQ(local_best(candidates).reference, 0);     // S_pat 7 and S_sem 1.0: references 0 and 1
  const auto ranked = local_rankings(std::vector<std::vector<JointCandidate>>{candidates});
  EXPECT_EQ(references(ranked[0]), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_DOUBLE_EQ(ranked[0][3].score, 5);
}

TEST(JointRule, APairWithoutAScoreIsNoLocalCandidateAndAddsNothingToTheJointSum) {
  // Scores of each query's candidates only: reference 0 is the semantic best but unscored, so its
  // Ŝ_pat is 0; references 1 and 2 are scored, 1 at 0 (a real zero is a local candidate).
  const std::vector<JointCandidate> candidates = {{0, 0.9, 0, false}, {1, 0.5, 0}, {2, 0.2, 4}};
  EXPECT_EQ(local_best(candidates).reference, 2);
  const std::vector<std::vector<JointCandidate>> queries = {candidates};
  const auto local = local_rankings(queries);
  EXPECT_EQ(references(local[0]), (std::vector<int>{2, 1}));
  // max 4: I_s = 0.9 + 0 against I_p = 0.2 + 1.0; every candidate is ranked.
  const auto joint = joint_rankings(queries, LocalNormalization::Trajectory);
  EXPECT_EQ(references(joint[0]), (std::vector<int>{2, 0, 1}));
  EXPECT_DOUBLE_EQ(joint[0][1].score, 0.9);
  // Only unscored candidates: nothing is a local candidate, and the joint rule takes I_s.
  const std::vector<std::vector<JointCandidate>> unscored = {{{0, 0.3, 0, false}, {1, 0.6, 0, false}}};
  EXPECT_TRUE(local_rankings(unscored)[0].empty());
  EXPECT_EQ(joint_rankings(unscored, LocalNormalization::Trajectory)[0][0].candidate.reference, 1);
}

// With S_pat from Patch-NetVLAD (LocalSource::PatchNetVlad), I_p is its reranked top-1 and S_pat
// its weighted score -sum_p w_p raw_p, before the z-scores it reranks by. Hand-made raw scores of
// query 0 (weights 0.9 and 0.1; lower is better), its NetVLAD candidates 0, 1 and 2:
//   size 0: -0.30 -0.31 -0.29   (z: 0, -1.2247, 1.2247)
//   size 1: -0.90 -0.10  0.00   (z: -1.4069, 0.5793, 0.8276)
// weighted: -0.36, -0.289, -0.261 (S_pat 0.36, 0.289, 0.261: reference 0 best), normalized:
// -0.1407, -1.0443, 1.1850 (reference 1 best). Reference 3, the semantic match, is no candidate:
// raw -0.20, -0.40 give S_pat 0.22.
TEST(JointRule, WithPatchNetVladIpIsItsRerankedTopOneAndSpatItsWeightedScore) {
  const std::vector<double> raw = {-0.30, -0.90, -0.31, -0.10, -0.29, 0.00};
  const std::vector<double> weights = {0.9, 0.1};
  const std::vector<double> normalized = normalised_scores(raw, 2, weights);
  EXPECT_NEAR(normalized[0], -0.1407, 1e-4);
  EXPECT_NEAR(normalized[1], -1.0443, 1e-4);
  EXPECT_NEAR(normalized[2], 1.1850, 1e-4);
  const auto s_pat = [&](double a, double b) { return -(weights[0] * a + weights[1] * b); };
  const std::vector<JointCandidate> query0 = {{0, 0.9, s_pat(-0.30, -0.90)},
                                              {1, 0.8, s_pat(-0.31, -0.10), true, true},
                                              {2, 0.5, s_pat(-0.29, 0.00)},
                                              {3, 1.0, s_pat(-0.20, -0.40)}};
  EXPECT_EQ(local_best(query0).reference, 1);
  // Query 0 alone (online): max = S_pat(0, p_0) = 0.289, Patch-NetVLAD's choice, not the 0.36 of
  // reference 0. I_s = 3 scores 1.0 + 0.22 / 0.289 = 1.7612, I_p = 1 scores 0.8 + 1 = 1.8: I_p
  // wins; the others follow by S_sem + Ŝ_pat (0: 0.9 + 0.36 / 0.289 = 2.1457, 3, 2: 1.4031).
  const std::vector<std::vector<JointCandidate>> alone = {query0};
  const auto online = joint_rankings(alone, LocalNormalization::Online);
  EXPECT_EQ(references(online[0]), (std::vector<int>{1, 0, 3, 2}));
  EXPECT_NEAR(online[0][0].score, 1.8, 1e-12);
  EXPECT_NEAR(online[0][1].score, 0.9 + 0.36 / 0.289, 1e-12);
  EXPECT_NEAR(best_local_max(alone), 0.289, 1e-12);
  // Taking the largest S_pat as I_p instead (reference 0, max 0.36) would choose 0: 0.9 + 1 beats 1.0 + 0.22 / 0.36.
  std::vector<std::vector<JointCandidate>> by_score = alone;
  by_score[0][1].local_choice = false;
  EXPECT_EQ(joint_rankings(by_score, LocalNormalization::Online)[0][0].candidate.reference, 0);

  // Query 1: I_p = 2 (its choice, S_pat 0.5), I_s = 0 (S_sem 1.5, S_pat 0.1). Over the trajectory
  // max = 0.5: query 0's I_s scores 1.0 + 0.44 = 1.44, I_p 0.8 + 0.578 = 1.378, so I_s wins; online
  // query 0 keeps its decision and query 1 (max 0.5) takes I_s: 1.5 + 0.2 = 1.7 > 0.4 + 1.
  const std::vector<std::vector<JointCandidate>> path = {query0, {{0, 1.5, 0.1}, {2, 0.4, 0.5, true, true}}};
  const auto whole = joint_rankings(path, LocalNormalization::Trajectory);
  EXPECT_EQ(whole[0][0].candidate.reference, 3);
  EXPECT_NEAR(whole[0][0].score, 1.44, 1e-12);
  const auto running = joint_rankings(path, LocalNormalization::Online);
  EXPECT_EQ(running[0][0].candidate.reference, 1);
  EXPECT_EQ(running[1][0].candidate.reference, 0);
  EXPECT_NEAR(running[1][0].score, 1.7, 1e-12);
  EXPECT_NEAR(best_local_max(path), 0.5, 1e-12);
  // The local ranking puts Patch-NetVLAD's choice first too, then the others by S_pat.
  EXPECT_EQ(references(local_rankings(alone)[0]), (std::vector<int>{1, 0, 2, 3}));
}

}  // namespace
}  // namespace fmloc
