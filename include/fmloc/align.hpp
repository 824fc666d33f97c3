#pragma once
// Aligning two recordings (fmloc align), as the paper does before measuring errors (section IV-A):
// the query and reference runs were recorded separately, so their trajectories live in different
// coordinate frames. Pairs of images that show the same place give one constraint each on the
// transform x_ref = s R x_query + t (s = 1 unless AlignOptions::similarity):
//  * a pair with the relative pose of the query camera in the reference camera's frame (given in
//    the pairs file) puts the query camera at T_ref · T_rel: its rotation and full position;
//  * a pair without one gets it from the images: ORB matches (the features layer's), the
//    essential matrix with RANSAC and cv::recoverPose, which give the rotation and the direction of
//    the query camera from the reference camera but no distance; the pair then puts the query
//    camera on that ray from the reference camera (the scale comes from the fit across pairs).
// Every pair's rotation gives a candidate R = R_ref R_rel R_queryᵀ. RANSAC over minimal samples
// (one given pair for a rigid fit, else two pairs: the first's rotation and the least-squares t
// and s of both) keeps the pairs that agree with the best hypothesis; the transform is refined on
// them: the chordal mean of their rotations (projected onto SO(3) by SVD), then the linear least
// squares t (and s) of their constraints for that rotation. Camera frames are OpenCV's (x right,
// y down, z forward), as TUM's.
//
//   const fmloc::Alignment a = fmloc::align_trajectories(reference, query, fmloc::read_align_pairs("pairs.csv"));
//   for (fmloc::Frame& f : query.frames) f.pose = fmloc::aligned(a, *f.pose);
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fmloc/export.hpp"
#include "fmloc/image.hpp"
#include "fmloc/core.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc {

struct FMLOC_API AlignPair {
  std::string query, reference;  // image names, as in the sequences
  std::optional<Pose> relative;  // the query camera in the reference camera's frame (camera-to-camera)
  // relative.t is only a direction (an essential matrix's, from another matcher): the pair then
  // puts the query camera on that ray, as an image pair does.
  bool direction_only = false;
};

// A CSV with a header naming the columns query and reference and, optionally, all of tx, ty, tz,
// qx, qy, qz, qw (the relative pose), in any order. Throws fmloc::Error naming the file and line.
FMLOC_API std::vector<AlignPair> read_align_pairs(const std::filesystem::path& file);

// A pinhole camera in pixels of the images as stored (both recordings share it).
struct FMLOC_API CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

struct FMLOC_API AlignOptions {
  double inlier_distance_m = 0.3;  // a pair agrees with a transform when it moves its query camera
  double inlier_angle_deg = 5;     // to within this distance (of its position, or of its ray) and
                                   // angle of where the pair puts it (reference-frame units)
  // Needed by pairs without a relative pose (their images give it).
  std::optional<CameraIntrinsics> intrinsics;
  bool similarity = false;  // estimate a scale s too (monocular SLAM trajectories); else s = 1
  // An image pair counts when its essential matrix keeps this many matches (fewer: the pair is
  // reported as rejected, without residuals); find_align_pairs keeps a query's best reference when
  // it has this many local-feature inliers.
  int min_inliers = 30;
  int query_stride = 1;  // find_align_pairs: only every query_stride-th query frame (1: all)
  // find_align_pairs reports its feature extraction (Progress::Step::LocalFeatures, every image of
  // both recordings) and its search (Step::Verify, the query images) here; false stops it with
  // fmloc::Cancelled.
  ProgressCallback on_progress;
};

// The relative pose of the query camera in the reference camera's frame from two images (the
// query and reference views of one camera): ORB matches, cv::findEssentialMat (USAC_ACCURATE, 1
// pixel of the 640-pixel feature images, seeded: the same answer every call) and cv::recoverPose. The
// translation has unit length: an essential matrix has no scale. nullopt when fewer than
// min_inliers matches agree. Throws fmloc::Error for an image that cannot be decoded.
struct FMLOC_API RelativePoseEstimate {
  Pose relative;
  int inliers = 0;  // matches consistent with the essential matrix and in front of both cameras
};
FMLOC_API std::optional<RelativePoseEstimate> estimate_relative_pose(const ImageInput& query, const ImageInput& reference,
                                                           const CameraIntrinsics& intrinsics, int min_inliers = 30);

// Pairs found from the images: each query frame (every query_stride-th) with the reference frame
// with the most local-feature inliers (ORB, homography RANSAC: the joint mode's S_pat), kept when
// it has at least min_inliers; no relative pose (align_trajectories then estimates it). It
// compares every query with every reference: (queries / stride) × references verifications, about
// half a millisecond each, and one feature extraction per image.
FMLOC_API std::vector<AlignPair> find_align_pairs(const Sequence& reference, const Sequence& query, const AlignOptions& options = {});

struct FMLOC_API PairResidual {
  std::string query, reference;
  double distance_m = 0, angle_deg = 0;  // under the final transform; NaN for an image pair that failed
  bool inlier = false;
  int matches = -1;  // an image pair's essential-matrix inliers (0: too few); -1 for a given relative pose
};

struct FMLOC_API Alignment {
  Pose transform;                   // the query world in the reference world's frame (rotation, t)
  double scale = 1;                 // s of x_ref = s R x_query + t (1 unless AlignOptions::similarity)
  std::vector<PairResidual> pairs;  // in the order given
  int inliers = 0;
};

// Throws fmloc::Error (naming AlignOptions::field for an option out of range) for no pairs, a pair
// naming an image the sequence lacks or a frame without a pose, a pair without a relative pose
// when AlignOptions::intrinsics is unset, fewer than two pairs agreeing, or inliers that do not fix
// the translation (image pairs whose rays are parallel).
FMLOC_API Alignment align_trajectories(const Sequence& reference, const Sequence& query, std::span<const AlignPair> pairs,
                             const AlignOptions& options = {});

// alignment.csv: query,reference,distance_m,angle_deg,inlier (1 or 0),matches (empty for a given
// relative pose), one row per pair (atomically); a failed image pair's residuals are empty.
FMLOC_API void write_alignment_csv(const std::filesystem::path& file, const Alignment& alignment);

// Throws fmloc::Error naming out (the command line's --out) when it is the reference or the query
// folder (std::filesystem::equivalent: also by another name; an out that does not exist yet is
// neither), whose poses.csv writing the aligned query there would replace.
FMLOC_API void check_aligned_output(const std::filesystem::path& out, const Sequence& reference, const Sequence& query);

// Writes the aligned query recording into the folder out (created): out/poses.csv (the query
// frames, poses moved by aligned(), a sequence for eval), out/<image> a link to each query image
// that exists, and out/alignment.csv. Checks out first (check_aligned_output) and throws
// fmloc::Error when out/<image> exists and is not a link.
FMLOC_API void write_aligned_sequence(const std::filesystem::path& out, const Sequence& reference, const Sequence& query,
                            const Alignment& alignment);

// transform · pose: a camera pose moved into the transform's frame.
FMLOC_API Pose transformed(const Pose& transform, const Pose& pose);
// A query camera pose in the reference frame: position s R t + t_T, rotation R R_pose.
FMLOC_API Pose aligned(const Alignment& alignment, const Pose& query_pose);

}  // namespace fmloc
