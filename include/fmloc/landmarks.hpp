#pragma once
// Landmark learning (paper, section IV-C, Table III): localize a query sequence against the map
// once with every object label and once without each label, and keep as landmarks the labels whose
// removal raises the mean translation error by at least a threshold (0.1 m in the paper).
//
//   const fmloc::LandmarkStudyResult study = fmloc::learn_landmarks(localizer, queries);
//   fmloc::LocalizerOptions filtered{.landmarks = study.landmarks};
#include <filesystem>
#include <string>
#include <vector>

#include "fmloc/fmloc.hpp"

namespace fmloc {

struct LandmarkOptions {
  double min_gain = 0.1;  // metres: a landmark's removal raises the mean error by at least this
};

struct LandmarkStudyResult {
  std::vector<std::string> labels;      // the map's object labels
  double baseline_error_m = 0;          // the mean error with every label
  std::vector<double> error_without_m;  // per label: the mean error with that label removed
  std::vector<std::string> landmarks;   // the labels whose removal raised it by >= min_gain, in label order
  int queries = 0, references = 0;
};

// The study over the queries (poses required), with the localizer's top_k and theta. A label's
// removal renormalizes the softmax over the rest, so the next label moves up; room labels stay
// those chosen over the full label list. Throws fmloc::Error for a map frame or query without a pose.
LandmarkStudyResult learn_landmarks(const Localizer& localizer, const Sequence& queries, const LandmarkOptions& options = {});

// The mean error of the queries' rank-1 matches with every label and with only the landmarks: how
// well landmarks learned elsewhere generalize.
struct LandmarkTest {
  double error_all_labels_m = 0, error_landmarks_m = 0;
  int queries = 0;
};
LandmarkTest test_landmarks(const Localizer& localizer, const Sequence& queries, const std::vector<std::string>& landmarks);

}  // namespace fmloc
