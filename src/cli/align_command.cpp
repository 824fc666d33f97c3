// fmloc align: the query recording's poses moved into the reference recording's frame.
#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli/args.hpp"
#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "fmloc/align.hpp"
#include "fmloc/core.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc::cli {
namespace {

namespace fs = std::filesystem;

Flags flags() {
  Flags flags;
  return flags.own("reference", "DIR", "the reference sequence (with poses)")
      .own("query", "DIR", "the query sequence (with poses in its own frame)")
      .own("pairs", "FILE", "CSV: query,reference[,tx,ty,tz,qx,qy,qz,qw] (the relative pose, camera-to-camera)")
      .own("intrinsics", "fx,fy,cx,cy", "the camera in pixels of the stored images (pairs without a relative pose)")
      .own("out", "DIR", "where poses.csv and alignment.csv go (created; neither the reference nor the query folder)")
      .rows<AlignOptions>();
}

CameraIntrinsics parse_intrinsics(const std::string& text) {
  std::array<double, 4> v{};
  const char* at = text.data();
  const char* const end = text.data() + text.size();
  for (std::size_t k = 0; k < v.size(); ++k) {
    const auto [next, ec] = std::from_chars(at, end, v[k]);
    const bool last = k + 1 == v.size();
    if (ec != std::errc() || !std::isfinite(v[k]) || (last ? next != end : (next == end || *next != ',')))
      throw Error("--intrinsics expects fx,fy,cx,cy (four numbers, pixels), got '" + text + "'");
    at = next + 1;
  }
  return {v[0], v[1], v[2], v[3]};
}

}  // namespace

std::string align_help() {
  return R"(usage: fmloc align --reference DIR --query DIR [--pairs FILE] [--intrinsics fx,fy,cx,cy]
                   [--similarity] --out DIR [options]

Moves the query recording's poses into the reference recording's coordinate frame, as the paper
aligns its runs before measuring errors. Each pair of images showing the same place constrains
the transform x_ref = s R x_query + t: a pair with the query camera's pose in the reference
camera's frame puts the query camera at T_ref * T_rel; a pair without one gets the rotation and
the direction of the query camera from the images (ORB matches, the essential matrix with RANSAC;
needs --intrinsics) and puts the query camera on that ray. RANSAC over the pairs keeps those that
agree with the best hypothesis, and the transform is refined on them (chordal-mean rotation, least-
squares translation and, with --similarity, scale). Without --pairs, each query image is paired
with the reference image with the most local-feature inliers (every query against every
reference). Writes DIR/poses.csv (the query frames, poses in the reference frame, a sequence for
fmloc eval; DIR/<image> links to the original query image), DIR/alignment.csv (each pair's
residual and whether it was kept) and prints the transform, the scale and the rejected pairs.

options:
)" + flags().help();
}

int run_align(const std::vector<std::string>& argv) {
  const Args args("fmloc align", argv, flags().specs());
  if (print_help_if_asked(args, align_help())) return 0;
  const fs::path out = args.required("out");
  const auto pairs_file = args.last("pairs");
  AlignOptions options;
  apply(args, options);
  if (const auto k = args.last("intrinsics")) options.intrinsics = parse_intrinsics(*k);
  options.on_progress = progress_lines("align");
  // Image pairs (automatic ones always) read the images; given relative poses need none.
  const bool needs_images = !pairs_file || options.intrinsics;
  const Sequence reference =
      read_sequence(args.required("reference"), {.require_poses = true, .require_image_files = needs_images});
  const Sequence query =
      read_sequence(args.required("query"), {.require_poses = true, .require_image_files = needs_images});
  check_aligned_output(out, reference, query);  // before the work, which may take minutes
  if (!pairs_file && !options.intrinsics)
    throw Error("without --pairs the pairs come from the images, whose relative poses need --intrinsics fx,fy,cx,cy");
  const std::vector<AlignPair> pairs = pairs_file ? read_align_pairs(*pairs_file) : find_align_pairs(reference, query, options);
  if (!pairs_file) {
    const std::size_t queries = (query.frames.size() + options.query_stride - 1) / options.query_stride;
    if (pairs.empty())
      throw Error(fmt::format("no query image has a reference image with {} local-feature inliers (of {} query and {} "
                              "reference images); give --pairs or a lower --min-inliers",
                              options.min_inliers, queries, reference.frames.size()));
    std::fprintf(stderr, "align: %zu pairs found among %zu query and %zu reference images\n", pairs.size(), queries,
                 reference.frames.size());
  }
  const Alignment alignment = align_trajectories(reference, query, pairs, options);
  write_aligned_sequence(out, reference, query, alignment);
  const Pose& t = alignment.transform;
  std::printf("align: %d of %zu pairs agree; query frame in the reference frame: t = (%g, %g, %g), q = (%g, %g, %g, %g), "
              "scale %g\n",
              alignment.inliers, alignment.pairs.size(), t.t[0], t.t[1], t.t[2], t.q[0], t.q[1], t.q[2], t.q[3],
              alignment.scale);
  for (const PairResidual& p : alignment.pairs)
    if (std::isnan(p.distance_m))
      std::printf("  rejected: %s / %s (%d essential-matrix inliers, fewer than %d)\n", printable(p.query).c_str(),
                  printable(p.reference).c_str(), p.matches, options.min_inliers);
    else if (!p.inlier)
      std::printf("  rejected: %s / %s (%.3f m, %.2f degrees off)\n", printable(p.query).c_str(),
                  printable(p.reference).c_str(), p.distance_m,
                  p.angle_deg);
  std::fprintf(stderr, "align: wrote %s and %s\n", (out / "poses.csv").c_str(), (out / "alignment.csv").c_str());
  return 0;
}

}  // namespace fmloc::cli
