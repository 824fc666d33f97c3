// fmloc align: the query recording's poses moved into the reference recording's frame.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "cli/args.hpp"
#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/align.hpp"
#include "fmloc/files.hpp"
#include "fmloc/sequence.hpp"

namespace fmloc::cli {
namespace {

std::string help() {
  const AlignOptions d;
  return fmt::format(R"(usage: fmloc align --reference DIR --query DIR --pairs FILE --out DIR [options]

Moves the query recording's poses into the reference recording's coordinate frame, as the paper
aligns its runs before measuring errors: each pair of images showing the same place, with the
query camera's pose in the reference camera's frame, gives a candidate transform
T = T_ref * T_rel * T_query^-1; RANSAC over the candidates keeps the pairs that agree with the best
one and the transform is refined on them (rigid: the pairs give the scale). Writes DIR/poses.csv
(the query frames, same image names, poses in the reference frame: a sequence for fmloc eval) and
DIR/alignment.csv (each pair's residual and whether it was kept), and prints the transform and
the rejected pairs. Pairs without a relative pose (estimating it from the images) are not
supported yet.

options:
  --reference DIR    the reference sequence (with poses)
  --query DIR        the query sequence (with poses in its own frame)
  --pairs FILE       CSV: query,reference,tx,ty,tz,qx,qy,qz,qw (the relative pose, camera-to-camera)
  --out DIR          where poses.csv and alignment.csv go (created)
  --inlier-distance M  a pair agrees within M metres (default {})
  --inlier-angle D   and D degrees (default {})
)",
                     d.inlier_distance_m, d.inlier_angle_deg);
}

}  // namespace

int run_align(const std::vector<std::string>& argv) {
  const Args args("fmloc align", argv,
                  {{"reference", true}, {"query", true}, {"pairs", true}, {"out", true}, {"inlier-distance", true},
                   {"inlier-angle", true}, {"help", false}});
  if (print_help_if_asked(args, help())) return 0;
  const std::filesystem::path out = args.required("out");
  const Sequence reference = read_sequence(args.required("reference"), {.require_poses = true, .require_image_files = false});
  Sequence query = read_sequence(args.required("query"), {.require_poses = true, .require_image_files = false});
  const std::vector<AlignPair> pairs = read_align_pairs(args.required("pairs"));
  AlignOptions options;
  options.inlier_distance_m = args.number("inlier-distance", options.inlier_distance_m);
  options.inlier_angle_deg = args.number("inlier-angle", options.inlier_angle_deg);
  const Alignment alignment = align_trajectories(reference, query, pairs, options);
  for (Frame& f : query.frames) f.pose = transformed(alignment.transform, *f.pose);
  std::filesystem::create_directories(out);
  write_poses_csv(out / "poses.csv", query.frames);
  write_alignment_csv(out / "alignment.csv", alignment);
  const Pose& t = alignment.transform;
  std::printf("align: %d of %zu pairs agree; query frame in the reference frame: t = (%g, %g, %g), q = (%g, %g, %g, %g)\n",
              alignment.inliers, alignment.pairs.size(), t.t[0], t.t[1], t.t[2], t.q[0], t.q[1], t.q[2], t.q[3]);
  for (const PairResidual& p : alignment.pairs)
    if (!p.inlier)
      std::printf("  rejected: %s / %s (%.3f m, %.2f degrees off)\n", p.query.c_str(), p.reference.c_str(), p.distance_m,
                  p.angle_deg);
  std::fprintf(stderr, "align: wrote %s and %s\n", (out / "poses.csv").c_str(), (out / "alignment.csv").c_str());
  return 0;
}

}  // namespace fmloc::cli
