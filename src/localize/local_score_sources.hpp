#pragma once
// Where a localization takes S_pat from: a score matrix another program computed (a file or the
// caller's matrix), the encoder's simulated local features (the synthetic world), or else the
// map's stored local features verified against the query images' own.
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "descriptor/scene_encoder.hpp"
#include "features/local_scores.hpp"
#include "fmloc/image.hpp"
#include "localize/map_matcher.hpp"

namespace fmloc {

class LocalScoreSource {
 public:
  virtual ~LocalScoreSource() = default;
  // True when the scores cover every reference (a full matrix), so that every reference is a candidate.
  virtual bool covers_every_reference() const = 0;
  // S_pat of the frames against the map's references (query i of the result is frames[i]). The
  // frames are the caller's frames first, first + 1, ... in the order it localizes them (a
  // trajectory's, or a batch's), for a matrix whose rows are in that order. on_progress(done,
  // total) after each frame whose features were extracted.
  virtual std::unique_ptr<LocalScores> scores_for(std::span<const ImageInput> frames, int first,
                                                  const std::function<void(int, int)>& on_progress = {}) const = 0;
};

// The map's stored local features. Throws fmloc::Error naming the map when a frame lacks them
// (built without local features, or by an fmloc before format version 2).
std::shared_ptr<const std::vector<LocalFeatures>> load_reference_features(const LoadedMap& map);
// The query frames' ORB features (decoded with the pixel limit) against those references.
std::unique_ptr<LocalScoreSource> feature_score_source(std::shared_ptr<const std::vector<LocalFeatures>> references,
                                                       std::uint64_t max_image_pixels);
// The encoder's simulated local features (SceneEncoder::simulated_local_scores), or null for an
// encoder that simulates none.
std::unique_ptr<LocalScoreSource> simulated_score_source(const SceneEncoder& encoder, const LoadedMap& map);

// A score matrix: a CSV or .npy file (match/score_matrix.hpp; a 1-D .npy with its pairs file), or
// values the caller holds (row-major, queries × the map's references). The rows are the queries
// query_names names, found by the frames' names; without query_names those the file names (a
// CSV's first column, the pairs file's); else the frames in the order they are localized. Errors
// name the file (or "LocalizerOptions::local_scores").
struct ScoreMatrixInput {
  std::filesystem::path file;
  std::vector<float> values;
  std::vector<std::string> query_names;
  bool are_distances = false;
  bool lower_is_better = false;
  std::filesystem::path pairs;
};
std::unique_ptr<LocalScoreSource> matrix_score_source(const LoadedMap& map, const ScoreMatrixInput& input);

}  // namespace fmloc
