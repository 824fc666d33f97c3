#pragma once
// Landmark learning (paper, section IV-C): localize the queries against the references with a set
// of object labels, as the landmark filter of that set does (fmloc/descriptor.hpp), and find
// the labels that matter. Two searches: the paper's leave-one-label-out study, which keeps the
// labels whose removal raises the mean translation error by at least 0.1 m (Table III), and a
// backward elimination, which removes labels from the full set while that lowers the error.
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
  int k = kDefaultTopK;       // the top-k labels of a descriptor
  double theta = kDefaultRoomThreshold;
  LandmarkRule rule = LandmarkRule::Intersect;     // how a label set filters each descriptor
  LandmarkEmpty empty = LandmarkEmpty::Fallback;   // what a descriptor the set leaves empty becomes
  // A query is never matched to a reference within this distance of it (< 0: no exclusion), so
  // that references that act as queries match neither themselves nor their neighbours.
  double exclude_radius_m = -1;
};

// How the queries fare with one label set.
struct StudyError {
  double mean_error_m = 0;     // over the queries that are not unknown; NaN when every one is
  int unknown = 0;             // queries refused (LandmarkEmpty::Unknown)
  int emptied_queries = 0;     // descriptors the set left without an object
  int emptied_references = 0;
};

struct LandmarkStudy {
  StudyError baseline;              // with every label
  std::vector<StudyError> without;  // per label: with every label but that one
};

// The leave-one-label-out study. Every frame's descriptor is what the landmark filter of the label
// set gives (landmark_objects, then settings.empty), each query is matched to its rank-1 reference
// under eq. 2 (equal totals to the lower reference) among those outside the exclusion radius, and
// the error is the mean over the queries of the distance to the matched reference's position. The
// results are landmark_study_naive's, bit for bit; threads spread the labels (0 = all cores).
// Throws fmloc::Error for frames without references or queries, cosine counts that differ, cosines
// or positions that are not finite, rooms outside `rooms`, bad settings, a query without a
// reference outside the radius, or a descriptor score that is 0 in float.
LandmarkStudy landmark_study(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                             const RoomTable& rooms, const StudySettings& settings, int threads = 0);

// The definition landmark_study follows, on one thread: for every label set, every descriptor anew
// with landmark_objects and every query matched with top_n_brute_force.
LandmarkStudy landmark_study_naive(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                                   const RoomTable& rooms, const StudySettings& settings);

// The error with one label set (strictly increasing label ids), as landmark_study computes it.
StudyError study_error(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                       const RoomTable& rooms, const StudySettings& settings, std::span<const int> labels,
                       int threads = 0);

// The landmarks of a leave-one-out study: the labels whose removal raised the error by at least
// min_gain_m, in label order.
std::vector<int> select_landmarks(const LandmarkStudy& study, double min_gain_m = kDefaultLandmarkGain);

// Backward elimination from the full label set: each step removes the label whose removal gives
// the lowest mean error (equal errors: the lower label), as long as that lowers the error by at
// least min_gain_m; one label always stays.
struct EliminationStep {
  int removed;       // the label
  StudyError error;  // with the labels left after its removal
};
struct Elimination {
  StudyError baseline;                   // with every label
  std::vector<StudyError> first_pass;    // per label, with every label but it: leave-one-out's `without`
  std::vector<EliminationStep> steps;
  std::vector<int> kept;                 // the labels left, increasing
};
Elimination greedy_elimination(std::span<const StudyFrame> references, std::span<const StudyFrame> queries,
                                      const RoomTable& rooms, const StudySettings& settings, double min_gain_m,
                                      int threads = 0);
// The same with every error from landmark_study_naive's definition.
Elimination greedy_elimination_naive(std::span<const StudyFrame> references,
                                            std::span<const StudyFrame> queries, const RoomTable& rooms,
                                            const StudySettings& settings, double min_gain_m);

}  // namespace fmloc
