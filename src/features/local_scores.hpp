#pragma once
// S_pat(i, r), the local-feature score of query i and reference r that the joint rule fuses with
// the semantic one: from local features (the map's stored ones against the query's), from a score
// matrix another program computed (Patch-NetVLAD, NetVLAD, match/score_matrix.hpp), or from the
// simulator.
#include <memory>
#include <span>
#include <vector>

#include "features/local_features.hpp"

namespace fmloc {

class LocalScores {
 public:
  virtual ~LocalScores() = default;
  // True when every pair has its score already (a matrix): the local best match is then taken over
  // every reference. Otherwise geometric verification of every pair is too slow, and it is taken
  // over each query's candidate set. score() is safe to call from several threads at once.
  virtual bool covers_every_reference() const = 0;
  virtual double score(int query, int reference) const = 0;
  // Scores that list only some pairs (a file of each query's candidates): whether the pair has a
  // score, and the references the query has one with, which join its candidate set. A pair without
  // is no candidate of local matching, and score() gives it 0.
  virtual bool scored(int /*query*/, int /*reference*/) const { return true; }
  virtual std::span<const int> listed(int /*query*/) const { return {}; }
  // The reference the source itself ranks first for the query (Patch-NetVLAD's reranked top-1), or
  // -1: the one with the highest score.
  virtual int chosen(int /*query*/) const { return -1; }
};

// Verifies query features against reference features (features/local_features.hpp).
class FeatureScores : public LocalScores {
 public:
  // The references are shared: a map's features serve every query.
  FeatureScores(std::vector<LocalFeatures> queries, std::shared_ptr<const std::vector<LocalFeatures>> references,
                LocalFeatureOptions options)
      : queries_(std::move(queries)), references_(std::move(references)), options_(options) {}
  bool covers_every_reference() const override { return false; }
  double score(int query, int reference) const override {
    return local_feature_score(queries_.at(query), references_->at(reference), options_);
  }

 private:
  std::vector<LocalFeatures> queries_;
  std::shared_ptr<const std::vector<LocalFeatures>> references_;
  LocalFeatureOptions options_;
};

}  // namespace fmloc
