#pragma once
// Landmark learning (paper, section IV-C): localize the queries against the references once with
// every object label and once without each label, and keep as landmarks the labels whose removal
// raises the mean translation error by at least 0.1 m (Table III).
#include <array>
#include <span>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "match/similarity.hpp"

namespace fmloc {

// The paper's threshold: a landmark's removal raises the mean error by at least this, in metres.
inline constexpr double kDefaultLandmarkGain = 0.1;

// A frame as the study sees it. Its room stays fixed while labels are removed: the room labels are
// those chosen over the full label list.
struct StudyFrame {
  std::vector<float> cosines;        // the raw cosine of every object label, in label order
  int room = -1;                     // index into the study's RoomTable, -1 = none
  std::array<double, 3> position{};  // metres
};

struct StudySettings {
  float logit_scale_exp = 0;  // exp(logit_scale) of the encoder; required
  int k = 5;                  // the top-k labels of a descriptor
  double theta = kDefaultRoomThreshold;
};

struct LandmarkStudy {
  double baseline_error_m = 0;          // the mean translation error with every label
  std::vector<double> error_without_m;  // per label: the mean error with that label removed
};

// The study: every frame's descriptor is top_k_active over the labels in play, each query is
// matched to its rank-1 reference under eq. 2 (equal totals to the lower reference), and the error
// is the mean over the queries of the distance to the matched reference's position. The results
// are landmark_study_naive's, bit for bit; threads spread the labels (0 = all cores). Throws
// fmloc::Error for frames without references or queries, cosine counts that differ, cosines or
// positions that are not finite, rooms outside `rooms`, bad settings, or a top-k score that is 0 in
// float.
LandmarkStudy landmark_study(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                             const RoomTable& rooms, const StudySettings& settings, int threads = 0);

// The definition landmark_study follows, on one thread: for every label, every descriptor anew
// with top_k_active and every query matched with top_n_brute_force.
LandmarkStudy landmark_study_naive(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                                   const RoomTable& rooms, const StudySettings& settings);

// The landmarks: the labels whose removal raised the error by at least min_gain_m, in label order.
std::vector<int> select_landmarks(const LandmarkStudy& study, double min_gain_m = kDefaultLandmarkGain);

}  // namespace fmloc
