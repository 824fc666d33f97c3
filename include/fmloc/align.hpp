#pragma once
// Aligning two recordings (fmloc align), as the paper does before measuring errors (section IV-A):
// the query and reference runs were recorded separately, so their trajectories live in different
// coordinate frames. Pairs of images that show the same place, each with the relative pose of the
// query camera in the reference camera's frame, give one candidate transform each,
// T = T_ref · T_rel · T_query⁻¹ (query world to reference world); RANSAC over the candidates
// (every candidate is tried as the hypothesis) keeps the pairs that agree with the best one, and
// the transform is refined on them: the chordal mean of their rotations (projected onto SO(3) by
// SVD), then the least-squares translation for that rotation. Rigid only: the scale is the pairs'.
//
//   const fmloc::Alignment a = fmloc::align_trajectories(reference, query, fmloc::read_align_pairs("pairs.csv"));
//   for (fmloc::Frame& f : query.frames) f.pose = fmloc::transformed(a.transform, *f.pose);
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fmloc/pose.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc {

struct AlignPair {
  std::string query, reference;  // image names, as in the sequences
  std::optional<Pose> relative;  // the query camera in the reference camera's frame (camera-to-camera)
};

// A CSV with a header naming the columns query and reference and, optionally, all of tx, ty, tz,
// qx, qy, qz, qw (the relative pose), in any order. Throws fmloc::Error naming the file and line.
std::vector<AlignPair> read_align_pairs(const std::filesystem::path& file);

struct AlignOptions {
  double inlier_distance_m = 0.3;  // a pair agrees with a transform when it moves its query camera
  double inlier_angle_deg = 5;     // to within this distance and angle of where the pair puts it
};

struct PairResidual {
  std::string query, reference;
  double distance_m = 0, angle_deg = 0;  // under the final transform
  bool inlier = false;
};

struct Alignment {
  Pose transform;                   // the query world in the reference world's frame
  std::vector<PairResidual> pairs;  // in the order given
  int inliers = 0;
};

// Throws fmloc::Error (naming AlignOptions::field for an option out of range) for no pairs, a pair
// naming an image the sequence lacks or a frame without a pose, a pair without a relative pose
// (the essential-matrix step from the images is not implemented), or fewer than two pairs agreeing.
Alignment align_trajectories(const Sequence& reference, const Sequence& query, std::span<const AlignPair> pairs,
                             const AlignOptions& options = {});

// alignment.csv: query,reference,distance_m,angle_deg,inlier (1 or 0), one row per pair (atomically).
void write_alignment_csv(const std::filesystem::path& file, const Alignment& alignment);

// transform · pose: a camera pose moved into the transform's frame.
Pose transformed(const Pose& transform, const Pose& pose);

}  // namespace fmloc
