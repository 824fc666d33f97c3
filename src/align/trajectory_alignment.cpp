#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/core.hpp>
#include <random>
#include <span>
#include <tuple>

#include "align/relative_pose.hpp"
#include "align/rotations.hpp"
#include "fmloc/align.hpp"
#include "fmloc/core.hpp"
#include "image/decode.hpp"
#include "io/csv.hpp"
#include "io/parallel.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {

// Two-pair RANSAC samples: each pair is tried with this many partners, drawn with a fixed seed
// (so the answer is the same every run); 20 partners find an all-inlier sample with 99.9%
// confidence down to an inlier share of 30% (1 - 0.3^20 per first pair that is an inlier).
constexpr int kPartnersPerPair = 20;
constexpr std::uint32_t kSampleSeed = 16;
// Least-squares systems whose smallest singular value is below this share of the largest do not
// fix the unknowns (parallel rays).
constexpr double kMinConditionShare = 1e-9;

struct Rigid {
  cv::Matx33d r;
  cv::Vec3d t;
};

Rigid rigid_of(const Pose& p) { return {rotation_of(p.q), {p.t[0], p.t[1], p.t[2]}}; }
Pose pose_of(const Rigid& m) { return {{m.t[0], m.t[1], m.t[2]}, quaternion_of(m.r)}; }
Rigid compose(const Rigid& a, const Rigid& b) { return {a.r * b.r, a.r * b.t + a.t}; }

// x_ref = s R x_query + t.
struct Similarity {
  cv::Matx33d r;
  cv::Vec3d t;
  double s = 1;
};

// What one pair says about the transform, in the reference frame.
struct PairConstraint {
  cv::Matx33d rotation;       // the transform's rotation it implies, R_ref R_rel R_queryᵀ
  cv::Vec3d query_centre;     // the query camera's position in the query frame
  cv::Vec3d anchor;           // a given pose: where it puts the query camera; images: the reference camera
  std::optional<cv::Vec3d> ray;  // images: the unit direction from the anchor to the query camera
  bool usable = true;         // false: an image pair whose essential matrix failed
};

const Frame& frame_named(const Sequence& sequence, const std::string& name, const char* which) {
  const auto it = std::ranges::find(sequence.frames, name, &Frame::name);
  if (it == sequence.frames.end())
    throw Error(fmt::format("align: pair image '{}' is not in the {} sequence {}", name, which, sequence.dir.string()));
  if (!it->pose) throw Error(fmt::format("align: {} image '{}' has no pose", which, name));
  return *it;
}

// How far the pair's query camera lands from where the pair puts it: from its point, or from its
// ray (half-line).
double distance_of(const Similarity& m, const PairConstraint& p) {
  const cv::Vec3d v = m.s * (m.r * p.query_centre) + m.t - p.anchor;
  if (!p.ray) return cv::norm(v);
  const double along = v.dot(*p.ray);
  return along > 0 ? cv::norm(v - along * *p.ray) : cv::norm(v);
}

// The least-squares t (and s) of the pairs' constraints P (s R c_q + t - anchor) = 0 for rotation
// r, P the identity for a given pose and the projection orthogonal to the ray for an image pair;
// nullopt when they do not fix the unknowns (or give a scale that is not positive).
std::optional<Similarity> fit_translation(const cv::Matx33d& r, std::span<const PairConstraint* const> pairs,
                                          bool similarity) {
  const int unknowns = similarity ? 4 : 3;
  cv::Matx44d normal = cv::Matx44d::zeros();
  cv::Vec4d right(0, 0, 0, 0);
  for (const PairConstraint* p : pairs) {
    const cv::Matx33d projection =
        p->ray ? cv::Matx33d::eye() - (*p->ray) * p->ray->t() : cv::Matx33d::eye();
    const cv::Vec3d rotated = r * p->query_centre;
    // Rows of A = [P | P R c_q] and b = P anchor (rigid: A = P, b = P (anchor - R c_q)).
    cv::Matx<double, 3, 4> a = cv::Matx<double, 3, 4>::zeros();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) a(i, j) = projection(i, j);
    const cv::Vec3d pr = projection * rotated;
    for (int i = 0; i < 3; ++i) a(i, 3) = similarity ? pr[i] : 0;
    const cv::Vec3d b = similarity ? projection * p->anchor : projection * (p->anchor - rotated);
    normal += a.t() * a;
    right += a.t() * b;
  }
  const cv::Mat n = cv::Mat(normal)(cv::Rect(0, 0, unknowns, unknowns)), y = cv::Mat(right)(cv::Rect(0, 0, 1, unknowns));
  cv::Mat w, u, vt;
  cv::SVD::compute(n, w, u, vt);
  if (!(w.at<double>(unknowns - 1) > kMinConditionShare * w.at<double>(0))) return std::nullopt;
  cv::Mat x;
  cv::solve(n, y, x, cv::DECOMP_SVD);
  Similarity m{r, {x.at<double>(0), x.at<double>(1), x.at<double>(2)}, similarity ? x.at<double>(3) : 1};
  if (!(m.s > 0)) return std::nullopt;
  return m;
}

// Each pair's constraint; pairs without a relative pose get it from their images (each image's
// features extracted once).
std::vector<PairConstraint> constraints_of(const Sequence& reference, const Sequence& query,
                                           std::span<const AlignPair> pairs, const AlignOptions& options,
                                           std::vector<int>& matches) {
  std::vector<const Frame*> reference_frames, query_frames;
  for (const AlignPair& p : pairs) {
    reference_frames.push_back(&frame_named(reference, p.reference, "reference"));
    query_frames.push_back(&frame_named(query, p.query, "query"));
    if (!p.relative && !options.intrinsics)
      throw Error(fmt::format("align: pair ({}, {}) has no relative pose; estimating it from the images needs "
                              "AlignOptions::intrinsics (fx,fy,cx,cy)",
                              p.query, p.reference));
  }
  matches.assign(pairs.size(), -1);
  std::vector<std::optional<Pose>> relative(pairs.size());
  std::vector<std::size_t> image_pairs;
  std::map<std::filesystem::path, ViewFeatures> views;  // the images of the image pairs
  for (std::size_t j = 0; j < pairs.size(); ++j) {
    relative[j] = pairs[j].relative;
    if (relative[j]) continue;
    image_pairs.push_back(j);
    views.try_emplace(reference_frames[j]->image);
    views.try_emplace(query_frames[j]->image);
  }
  if (!image_pairs.empty()) {
    check_intrinsics(*options.intrinsics);
    std::vector<std::pair<const std::filesystem::path, ViewFeatures>*> entries;
    for (auto& entry : views) entries.push_back(&entry);
    parallel_for(int(entries.size()), [&](int i) { entries[i]->second = view_features(decode_image_file(entries[i]->first)); });
    parallel_for(int(image_pairs.size()), [&](int k) {
      const std::size_t j = image_pairs[k];
      const auto estimate = relative_pose(views.at(query_frames[j]->image), views.at(reference_frames[j]->image),
                                          *options.intrinsics, options.min_inliers);
      matches[j] = estimate ? estimate->inliers : 0;
      if (estimate) relative[j] = estimate->relative;
    });
  }
  std::vector<PairConstraint> out;
  for (std::size_t j = 0; j < pairs.size(); ++j) {
    const Rigid ref = rigid_of(*reference_frames[j]->pose), q = rigid_of(*query_frames[j]->pose);
    if (!relative[j]) {
      out.push_back({ref.r, q.t, ref.t, std::nullopt, false});
      continue;
    }
    const Rigid target = compose(ref, rigid_of(*relative[j]));
    const cv::Matx33d rotation = target.r * q.r.t();
    if (pairs[j].relative && !pairs[j].direction_only) {
      out.push_back({rotation, q.t, target.t, std::nullopt, true});
      continue;
    }
    const cv::Vec3d direction = ref.r * rigid_of(*relative[j]).t;  // in the reference frame
    const double length = cv::norm(direction);
    if (!(length > 0))
      throw Error(fmt::format("align: pair ({}, {}) gives a direction of length 0", pairs[j].query, pairs[j].reference));
    out.push_back({rotation, q.t, ref.t, direction / length, true});
  }
  return out;
}

}  // namespace

void write_alignment_csv(const std::filesystem::path& file, const Alignment& alignment) {
  std::string csv = "query,reference,distance_m,angle_deg,inlier,matches\n";
  for (const PairResidual& p : alignment.pairs) {
    const bool failed = std::isnan(p.distance_m);
    csv += fmt::format("{},{},{},{},{},{}\n", csv_field(p.query), csv_field(p.reference),
                       failed ? "" : fmt::format("{}", p.distance_m), failed ? "" : fmt::format("{}", p.angle_deg),
                       p.inlier ? 1 : 0, p.matches < 0 ? "" : std::to_string(p.matches));
  }
  write_file_atomic(file, csv);
}

namespace {

// out is folder, or the same folder by another name (a link, "a/../a").
bool same_folder(const std::filesystem::path& out, const std::filesystem::path& folder) {
  std::error_code ec;
  return std::filesystem::exists(out, ec) && std::filesystem::equivalent(out, folder, ec);
}

// out/<name> links to the query image, so that out is a sequence whose images are the originals.
void link_image(const std::filesystem::path& out, const Frame& frame) {
  namespace fs = std::filesystem;
  const fs::path link = out / frame.name;
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(link, ec))) fs::remove(link);
  else if (fs::exists(fs::symlink_status(link, ec)))
    throw Error(link.string() + ": exists and is not a link; choose an empty --out folder");
  fs::create_directories(link.parent_path());
  fs::create_symlink(fs::absolute(frame.image), link);
}

}  // namespace

void check_aligned_output(const std::filesystem::path& out, const Sequence& reference, const Sequence& query) {
  for (const auto& [folder, what] : {std::pair{&reference.dir, "reference"}, std::pair{&query.dir, "query"}})
    if (same_folder(out, *folder))
      throw Error(fmt::format("the output folder {} (--out) is the {} folder, whose poses.csv the aligned query "
                              "would replace; choose another folder",
                              printable(out.string()), what));
}

void write_aligned_sequence(const std::filesystem::path& out, const Sequence& reference, const Sequence& query,
                            const Alignment& alignment) {
  check_aligned_output(out, reference, query);
  std::filesystem::create_directories(out);
  std::vector<Frame> frames = query.frames;
  std::error_code ec;
  for (Frame& f : frames) {
    if (!f.pose) throw Error(fmt::format("query frame {} has no pose to align", f.name));
    f.pose = aligned(alignment, *f.pose);
    if (std::filesystem::exists(f.image, ec)) link_image(out, f);
  }
  write_poses_csv(out / "poses.csv", frames);
  write_alignment_csv(out / "alignment.csv", alignment);
}

Pose transformed(const Pose& transform, const Pose& pose) { return pose_of(compose(rigid_of(transform), rigid_of(pose))); }

Pose aligned(const Alignment& alignment, const Pose& query_pose) {
  const Rigid m = rigid_of(alignment.transform), p = rigid_of(query_pose);
  return pose_of({m.r * p.r, alignment.scale * (m.r * p.t) + m.t});
}

Alignment align_trajectories(const Sequence& reference, const Sequence& query, std::span<const AlignPair> pairs,
                             const AlignOptions& options) {
  if (!(options.inlier_distance_m > 0 && std::isfinite(options.inlier_distance_m)))
    throw Error(fmt::format("AlignOptions::inlier_distance_m must be positive, not {}", options.inlier_distance_m));
  if (!(options.inlier_angle_deg > 0 && options.inlier_angle_deg < 180))
    throw Error(fmt::format("AlignOptions::inlier_angle_deg must be in (0, 180), not {}", options.inlier_angle_deg));
  if (options.min_inliers < 5)
    throw Error(fmt::format("AlignOptions::min_inliers must be at least 5 (the essential matrix's minimum), not {}",
                            options.min_inliers));
  if (pairs.empty()) throw Error("align: no pairs");
  std::vector<int> matches;
  const std::vector<PairConstraint> constraints = constraints_of(reference, query, pairs, options, matches);
  const auto residual = [&](const Similarity& m, const PairConstraint& p) {
    return std::pair(distance_of(m, p), angle_deg(m.r, p.rotation));
  };
  const auto agrees = [&](const std::pair<double, double>& r) {
    return r.first <= options.inlier_distance_m && r.second <= options.inlier_angle_deg;
  };
  std::vector<std::size_t> usable;
  for (std::size_t j = 0; j < constraints.size(); ++j)
    if (constraints[j].usable) usable.push_back(j);
  // RANSAC over minimal samples: pair i's rotation, and the translation (and scale) of pair i alone
  // when it fixes them (a given pose, rigid), else of pair i with each of its partners.
  std::mt19937 random(kSampleSeed);
  std::optional<Similarity> best;
  int best_count = -1;
  double best_cost = 0;
  const auto try_hypothesis = [&](const std::optional<Similarity>& hypothesis) {
    if (!hypothesis) return;
    int count = 0;
    double cost = 0;
    for (const std::size_t j : usable) {
      const auto r = residual(*hypothesis, constraints[j]);
      if (agrees(r)) {
        ++count;
        cost += r.first;
      }
    }
    if (count > best_count || (count == best_count && cost < best_cost)) {
      best = hypothesis;
      best_count = count;
      best_cost = cost;
    }
  };
  for (const std::size_t i : usable) {
    const PairConstraint& first = constraints[i];
    if (!first.ray && !options.similarity) {
      const PairConstraint* sample[] = {&first};
      try_hypothesis(fit_translation(first.rotation, sample, false));
      continue;
    }
    std::vector<std::size_t> partners;
    for (const std::size_t j : usable)
      if (j != i) partners.push_back(j);
    if (int(partners.size()) > kPartnersPerPair) {
      std::shuffle(partners.begin(), partners.end(), random);
      partners.resize(kPartnersPerPair);
    }
    for (const std::size_t j : partners) {
      const PairConstraint* sample[] = {&first, &constraints[j]};
      try_hypothesis(fit_translation(first.rotation, sample, options.similarity));
    }
  }
  if (best_count < 2)
    throw Error(fmt::format("align: no two of the {} pairs agree on a transform (within {} m and {} degrees)",
                            pairs.size(), options.inlier_distance_m, options.inlier_angle_deg));
  // Refined on the inliers: R the chordal mean of their rotations, then their least-squares t (and s).
  cv::Matx33d sum = cv::Matx33d::zeros();
  std::vector<const PairConstraint*> inliers;
  for (const std::size_t j : usable)
    if (agrees(residual(*best, constraints[j]))) {
      inliers.push_back(&constraints[j]);
      sum += constraints[j].rotation;
    }
  const std::optional<Similarity> m = fit_translation(nearest_rotation(sum), inliers, options.similarity);
  if (!m)
    throw Error(fmt::format("align: the {} agreeing pairs do not fix the translation{} (image pairs whose rays are "
                            "parallel); add pairs from other places or with given relative poses",
                            inliers.size(), options.similarity ? " and scale" : ""));
  Alignment out{pose_of({m->r, m->t}), m->s, {}, 0};
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t j = 0; j < pairs.size(); ++j) {
    PairResidual row{pairs[j].query, pairs[j].reference, kNaN, kNaN, false, matches[j]};
    if (constraints[j].usable) {
      std::tie(row.distance_m, row.angle_deg) = residual(*m, constraints[j]);
      row.inlier = agrees({row.distance_m, row.angle_deg});
    }
    out.pairs.push_back(row);
    out.inliers += row.inlier;
  }
  return out;
}

}  // namespace fmloc
