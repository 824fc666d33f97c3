#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <opencv2/core.hpp>

#include "fmloc/align.hpp"
#include "fmloc/error.hpp"
#include "fmloc/files.hpp"
#include "io/csv.hpp"

namespace fmloc {
namespace {

constexpr std::array<std::string_view, 7> kPoseColumns = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
constexpr double kMaxQuaternionNormError = 1e-3;

struct Rigid {
  cv::Matx33d r;
  cv::Vec3d t;
};

cv::Matx33d rotation_of(const std::array<double, 4>& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
          2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
          2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
}

std::array<double, 4> quaternion_of(const cv::Matx33d& m) {
  // Shepperd's method: the largest of w, x, y, z first, for precision.
  const double trace = m(0, 0) + m(1, 1) + m(2, 2);
  std::array<double, 4> q;
  if (trace > 0) {
    const double s = 2 * std::sqrt(1 + trace);
    q = {(m(2, 1) - m(1, 2)) / s, (m(0, 2) - m(2, 0)) / s, (m(1, 0) - m(0, 1)) / s, s / 4};
  } else if (m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2)) {
    const double s = 2 * std::sqrt(1 + m(0, 0) - m(1, 1) - m(2, 2));
    q = {s / 4, (m(0, 1) + m(1, 0)) / s, (m(0, 2) + m(2, 0)) / s, (m(2, 1) - m(1, 2)) / s};
  } else if (m(1, 1) > m(2, 2)) {
    const double s = 2 * std::sqrt(1 + m(1, 1) - m(0, 0) - m(2, 2));
    q = {(m(0, 1) + m(1, 0)) / s, s / 4, (m(1, 2) + m(2, 1)) / s, (m(0, 2) - m(2, 0)) / s};
  } else {
    const double s = 2 * std::sqrt(1 + m(2, 2) - m(0, 0) - m(1, 1));
    q = {(m(0, 2) + m(2, 0)) / s, (m(1, 2) + m(2, 1)) / s, s / 4, (m(1, 0) - m(0, 1)) / s};
  }
  if (q[3] < 0)
    for (double& c : q) c = -c;
  return q;
}

Rigid rigid_of(const Pose& p) { return {rotation_of(p.q), {p.t[0], p.t[1], p.t[2]}}; }
Pose pose_of(const Rigid& m) { return {{m.t[0], m.t[1], m.t[2]}, quaternion_of(m.r)}; }
Rigid compose(const Rigid& a, const Rigid& b) { return {a.r * b.r, a.r * b.t + a.t}; }
Rigid inverse(const Rigid& a) { return {a.r.t(), -(a.r.t() * a.t)}; }

double angle_deg(const cv::Matx33d& a, const cv::Matx33d& b) {
  const cv::Matx33d d = a.t() * b;
  const double c = std::clamp((d(0, 0) + d(1, 1) + d(2, 2) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / std::numbers::pi;
}

// The nearest rotation to m (Frobenius): U diag(1, 1, det(U Vᵀ)) Vᵀ.
cv::Matx33d nearest_rotation(const cv::Matx33d& m) {
  cv::Matx33d u, vt;
  cv::Matx31d w;
  cv::SVD::compute(m, w, u, vt);
  const double d = cv::determinant(u * vt) < 0 ? -1 : 1;
  return u * cv::Matx33d(1, 0, 0, 0, 1, 0, 0, 0, d) * vt;
}

// One pair in the reference frame: where it puts the query camera, and the query camera's own pose.
struct PairPoses {
  Rigid target;  // T_ref · T_rel
  Rigid query;   // T_query
};

const Frame& frame_named(const Sequence& sequence, const std::string& name, const char* which) {
  const auto it = std::ranges::find(sequence.frames, name, &Frame::name);
  if (it == sequence.frames.end())
    throw Error(fmt::format("align: pair image '{}' is not in the {} sequence {}", name, which, sequence.dir.string()));
  if (!it->pose) throw Error(fmt::format("align: {} image '{}' has no pose", which, name));
  return *it;
}

}  // namespace

std::vector<AlignPair> read_align_pairs(const std::filesystem::path& file) {
  const std::vector<Record> records = parse_csv(read_file(file), file);
  if (records.empty()) throw Error(file.string() + ": empty (expected the header query,reference[,tx,ty,tz,qx,qy,qz,qw])");
  const std::vector<std::string>& header = records.front().fields;
  const auto column = [&](std::string_view name) -> std::optional<std::size_t> {
    const auto it = std::ranges::find(header, name);
    return it == header.end() ? std::nullopt : std::optional(static_cast<std::size_t>(it - header.begin()));
  };
  const auto query = column("query"), reference = column("reference");
  if (!query || !reference) throw Error(file.string() + ":1: the header must name the columns query and reference");
  std::array<std::optional<std::size_t>, 7> pose;
  for (std::size_t k = 0; k < pose.size(); ++k) pose[k] = column(kPoseColumns[k]);
  const bool with_pose = std::ranges::all_of(pose, [](const auto& c) { return c.has_value(); });
  if (!with_pose && std::ranges::any_of(pose, [](const auto& c) { return c.has_value(); }))
    throw Error(file.string() + ":1: the relative pose needs all of tx, ty, tz, qx, qy, qz, qw");
  std::vector<AlignPair> pairs;
  for (const Record& record : std::span(records).subspan(1)) {
    const Location where{file, record.line};
    if (record.fields.size() != header.size())
      where.fail(fmt::format("{} fields, the header has {}", record.fields.size(), header.size()));
    AlignPair pair{record.fields[*query], record.fields[*reference], std::nullopt};
    if (with_pose) {
      std::array<double, 7> v;
      for (std::size_t k = 0; k < v.size(); ++k) v[k] = parse_number(record.fields[*pose[k]], kPoseColumns[k], where);
      const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
      if (!(std::abs(norm - 1) <= kMaxQuaternionNormError))
        where.fail(fmt::format("quaternion (qx, qy, qz, qw) has norm {}, not 1", norm));
      pair.relative = Pose{{v[0], v[1], v[2]}, {v[3] / norm, v[4] / norm, v[5] / norm, v[6] / norm}};
    }
    pairs.push_back(std::move(pair));
  }
  if (pairs.empty()) throw Error(file.string() + ": lists no pairs");
  return pairs;
}

void write_alignment_csv(const std::filesystem::path& file, const Alignment& alignment) {
  std::string csv = "query,reference,distance_m,angle_deg,inlier\n";
  for (const PairResidual& p : alignment.pairs)
    csv += fmt::format("{},{},{},{},{}\n", csv_field(p.query), csv_field(p.reference), p.distance_m, p.angle_deg,
                       p.inlier ? 1 : 0);
  write_file_atomic(file, csv);
}

Pose transformed(const Pose& transform, const Pose& pose) { return pose_of(compose(rigid_of(transform), rigid_of(pose))); }

Alignment align_trajectories(const Sequence& reference, const Sequence& query, std::span<const AlignPair> pairs,
                             const AlignOptions& options) {
  if (!(options.inlier_distance_m > 0 && std::isfinite(options.inlier_distance_m)))
    throw Error(fmt::format("AlignOptions::inlier_distance_m must be positive, not {}", options.inlier_distance_m));
  if (!(options.inlier_angle_deg > 0 && options.inlier_angle_deg < 180))
    throw Error(fmt::format("AlignOptions::inlier_angle_deg must be in (0, 180), not {}", options.inlier_angle_deg));
  if (pairs.empty()) throw Error("align: no pairs");
  std::vector<PairPoses> poses;
  for (const AlignPair& p : pairs) {
    if (!p.relative)
      throw Error(fmt::format("align: pair ({}, {}) has no relative pose; estimating it from the images (the "
                              "essential matrix) is not implemented: give tx..qw in the pairs file",
                              p.query, p.reference));
    const Rigid ref = rigid_of(*frame_named(reference, p.reference, "reference").pose);
    poses.push_back({compose(ref, rigid_of(*p.relative)), rigid_of(*frame_named(query, p.query, "query").pose)});
  }
  // Residual of pair j under a transform: how far it moves the query camera from the pair's target.
  const auto residual = [&](const Rigid& m, const PairPoses& p) {
    const Rigid moved = compose(m, p.query);
    return std::pair(cv::norm(moved.t - p.target.t), angle_deg(moved.r, p.target.r));
  };
  const auto agrees = [&](const std::pair<double, double>& r) {
    return r.first <= options.inlier_distance_m && r.second <= options.inlier_angle_deg;
  };
  // RANSAC with every candidate as a hypothesis (one pair is a minimal sample).
  std::size_t best = 0;
  int best_count = -1;
  double best_cost = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Rigid hypothesis = compose(poses[i].target, inverse(poses[i].query));
    int count = 0;
    double cost = 0;
    for (const PairPoses& p : poses) {
      const auto r = residual(hypothesis, p);
      if (agrees(r)) {
        ++count;
        cost += r.first;
      }
    }
    if (count > best_count || (count == best_count && cost < best_cost)) {
      best = i;
      best_count = count;
      best_cost = cost;
    }
  }
  if (best_count < 2)
    throw Error(fmt::format("align: no two of the {} pairs agree on a transform (within {} m and {} degrees)",
                            pairs.size(), options.inlier_distance_m, options.inlier_angle_deg));
  // Refined on the inliers: R the chordal mean of R_target R_queryᵀ, t the mean of t_target - R t_query.
  const Rigid hypothesis = compose(poses[best].target, inverse(poses[best].query));
  cv::Matx33d sum = cv::Matx33d::zeros();
  std::vector<const PairPoses*> inliers;
  for (const PairPoses& p : poses)
    if (agrees(residual(hypothesis, p))) {
      inliers.push_back(&p);
      sum += p.target.r * p.query.r.t();
    }
  Rigid m{nearest_rotation(sum), {0, 0, 0}};
  for (const PairPoses* p : inliers) m.t += (p->target.t - m.r * p->query.t) * (1.0 / inliers.size());
  Alignment out{pose_of(m), {}, 0};
  for (std::size_t j = 0; j < pairs.size(); ++j) {
    const auto [distance, angle] = residual(m, poses[j]);
    const bool inlier = distance <= options.inlier_distance_m && angle <= options.inlier_angle_deg;
    out.pairs.push_back({pairs[j].query, pairs[j].reference, distance, angle, inlier});
    out.inliers += inlier;
  }
  return out;
}

}  // namespace fmloc
