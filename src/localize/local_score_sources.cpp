#include "localize/local_score_sources.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <unordered_map>

#include "fmloc/core.hpp"
#include "image/image_input.hpp"
#include "io/parallel.hpp"
#include "match/score_matrix.hpp"

namespace fmloc {
namespace {

std::vector<std::string> names_of(std::span<const ImageInput> frames) {
  std::vector<std::string> names;
  for (const ImageInput& f : frames) names.push_back(f.name());
  return names;
}

std::vector<std::string> reference_names(const LoadedMap& map) {
  std::vector<std::string> names;
  for (const StoredFrame& f : map.frames) names.push_back(f.frame.name);
  return names;
}

class FeatureSource : public LocalScoreSource {
 public:
  FeatureSource(std::shared_ptr<const std::vector<LocalFeatures>> references, std::uint64_t max_pixels)
      : references_(std::move(references)), max_pixels_(max_pixels) {}
  bool covers_every_reference() const override { return false; }
  std::unique_ptr<LocalScores> scores_for(std::span<const ImageInput> frames, int,
                                          const std::function<void(int, int)>& on_progress) const override {
    const LocalFeatureOptions options;
    std::vector<LocalFeatures> features(frames.size());
    std::atomic<int> done = 0;
    std::mutex progress;
    parallel_for(static_cast<int>(frames.size()), [&](int i) {
      features[i] = extract_local_features(decode_input(frames[i], max_pixels_), options);
      const int finished = ++done;
      if (on_progress) {
        const std::lock_guard lock(progress);
        on_progress(finished, static_cast<int>(frames.size()));
      }
    });
    return std::make_unique<FeatureScores>(std::move(features), references_, options);
  }

 private:
  std::shared_ptr<const std::vector<LocalFeatures>> references_;
  std::uint64_t max_pixels_;
};

class SimulatedSource : public LocalScoreSource {
 public:
  SimulatedSource(const SceneEncoder& encoder, std::vector<std::string> references)
      : encoder_(encoder), references_(std::move(references)) {}
  bool covers_every_reference() const override { return false; }
  std::unique_ptr<LocalScores> scores_for(std::span<const ImageInput> frames, int,
                                          const std::function<void(int, int)>&) const override {
    return encoder_.simulated_local_scores(names_of(frames), references_);
  }

 private:
  const SceneEncoder& encoder_;
  std::vector<std::string> references_;
};

// Rows of a matrix picked for the frames at hand.
class MatrixRows : public LocalScores {
 public:
  MatrixRows(std::shared_ptr<const ScoreMatrix> matrix, std::vector<int> rows)
      : matrix_(std::move(matrix)), rows_(std::move(rows)) {}
  bool covers_every_reference() const override { return !matrix_->listed; }
  double score(int query, int reference) const override { return matrix_->find(rows_.at(query), reference).value_or(0); }
  bool scored(int query, int reference) const override { return matrix_->find(rows_.at(query), reference).has_value(); }
  std::span<const int> listed(int query) const override { return matrix_->listed_references(rows_.at(query)); }

 private:
  std::shared_ptr<const ScoreMatrix> matrix_;
  std::vector<int> rows_;
};

class MatrixSource : public LocalScoreSource {
 public:
  MatrixSource(std::shared_ptr<const ScoreMatrix> matrix, std::vector<std::string> query_names, std::string source)
      : matrix_(std::move(matrix)), source_(std::move(source)) {
    for (std::size_t i = 0; i < query_names.size(); ++i) row_of_.emplace(std::move(query_names[i]), static_cast<int>(i));
  }
  bool covers_every_reference() const override { return !matrix_->listed; }
  std::unique_ptr<LocalScores> scores_for(std::span<const ImageInput> frames, int first,
                                          const std::function<void(int, int)>&) const override {
    std::vector<int> rows;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (row_of_.empty()) {
        const int row = first + static_cast<int>(i);
        if (row >= matrix_->queries)
          throw Error(fmt::format("{}: {} rows of scores, but frame {} (\"{}\") is to be localized", source_,
                                  matrix_->queries, row + 1, frames[i].name()));
        rows.push_back(row);
      } else {
        const auto it = row_of_.find(frames[i].name());
        if (it == row_of_.end()) throw Error(fmt::format("{}: no scores for query \"{}\"", source_, frames[i].name()));
        rows.push_back(it->second);
      }
    }
    return std::make_unique<MatrixRows>(matrix_, std::move(rows));
  }

 private:
  std::shared_ptr<const ScoreMatrix> matrix_;
  std::unordered_map<std::string, int> row_of_;  // empty: rows in localization order
  std::string source_;
};

}  // namespace

std::shared_ptr<const std::vector<LocalFeatures>> load_reference_features(const LoadedMap& map) {
  const std::string extractor = local_feature_identity(LocalFeatureOptions{});
  std::vector<std::optional<LocalFeatures>> stored =
      MapStore::open(map.file, MapStore::Mode::ReadOnly).local_features(extractor);
  const auto missing = std::ranges::count_if(stored, [](const auto& f) { return !f.has_value(); });
  if (missing > 0)
    throw Error(fmt::format("{}: {} of {} frames have no local features of {} (a map built without local features "
                            "or by an older fmloc); run fmloc map build again to add them",
                            map.file.string(), missing, stored.size(), extractor));
  auto features = std::make_shared<std::vector<LocalFeatures>>();
  for (std::optional<LocalFeatures>& f : stored) features->push_back(std::move(*f));
  return features;
}

std::unique_ptr<LocalScoreSource> feature_score_source(std::shared_ptr<const std::vector<LocalFeatures>> references,
                                                       std::uint64_t max_image_pixels) {
  return std::make_unique<FeatureSource>(std::move(references), max_image_pixels);
}

std::unique_ptr<LocalScoreSource> simulated_score_source(const SceneEncoder& encoder, const LoadedMap& map) {
  const std::vector<std::string> references = reference_names(map);
  if (!encoder.simulated_local_scores({}, references)) return nullptr;
  return std::make_unique<SimulatedSource>(encoder, references);
}

std::unique_ptr<LocalScoreSource> matrix_score_source(const LoadedMap& map, const ScoreMatrixInput& input) {
  const std::vector<std::string> references = reference_names(map);
  const ScoreMatrixOptions options{input.are_distances, input.lower_is_better, input.pairs};
  if (input.file.empty()) {
    const std::string source = "LocalizerOptions::local_scores";
    if (input.values.size() % std::max<std::size_t>(references.size(), 1) != 0)
      throw Error(fmt::format("{}: {} values are no whole number of rows of {} references", source,
                              input.values.size(), references.size()));
    const int rows = static_cast<int>(input.values.size() / references.size());
    if (!input.query_names.empty() && input.query_names.size() != static_cast<std::size_t>(rows))
      throw Error(fmt::format("{}: {} rows but {} query names", source, rows, input.query_names.size()));
    return std::make_unique<MatrixSource>(
        std::make_shared<const ScoreMatrix>(
            score_matrix_of(input.values, rows, static_cast<int>(references.size()), source, options)),
        input.query_names, source);
  }
  std::vector<std::string> queries = input.query_names;
  if (queries.empty()) queries = score_matrix_queries(input.file, input.pairs);
  if (queries.empty() && is_npy(input.file))
    throw Error(fmt::format("{}: a .npy file's rows need their query names (LocalizerOptions::local_scores.query_names)",
                            input.file.string()));
  auto matrix = std::make_shared<const ScoreMatrix>(read_score_matrix(input.file, queries, references, options));
  return std::make_unique<MatrixSource>(std::move(matrix), std::move(queries), input.file.string());
}

}  // namespace fmloc
