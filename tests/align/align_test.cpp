// Aligning two recordings (fmloc align) on the synthetic floor: the query run moved by a known
// random rigid transform, pairs of each query frame with its nearest reference frame and their
// ground-truth relative pose (plus noise, standing in for the image step), recovered exactly,
// with noise, and with 30 % wrong pairs; and fmloc eval on the aligned output.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include <fmt/format.h>

#include "fmloc/align.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/core.hpp"
#include "fmloc/results.hpp"
#include "fmloc/sequence.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

// Hamilton product a · b and the conjugate, quaternions x, y, z, w.
std::array<double, 4> multiply(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  return {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1], a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
          a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3], a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
}
Pose inverse(const Pose& p) {
  const std::array<double, 4> q{-p.q[0], -p.q[1], -p.q[2], p.q[3]};
  const Pose r = transformed({{0, 0, 0}, q}, {{-p.t[0], -p.t[1], -p.t[2]}, {0, 0, 0, 1}});
  return {r.t, q};
}
Pose random_rotation_pose(std::mt19937& random, double max_angle_rad, double max_shift_m) {
  std::normal_distribution<double> g;
  std::array<double, 3> axis{g(random), g(random), g(random)};
  const double n = std::hypot(axis[0], axis[1], axis[2]);
  const double angle = std::uniform_real_distribution<double>(0, max_angle_rad)(random);
  std::uniform_real_distribution<double> shift(-max_shift_m, max_shift_m);
  const double s = std::sin(angle / 2);
  return {{shift(random), shift(random), shift(random)}, {axis[0] / n * s, axis[1] / n * s, axis[2] / n * s, std::cos(angle / 2)}};
}
double angle_deg(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  const double dot = std::abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
  return 2 * std::acos(std::min(1.0, dot)) * 180 / std::numbers::pi;
}
double distance(const Pose& a, const Pose& b) { return std::hypot(a.t[0] - b.t[0], a.t[1] - b.t[1], a.t[2] - b.t[2]); }

struct Case {
  test::TempDir dir;
  Sequence reference, query, moved;  // moved: the query run in another frame
  Alignment motion;                  // moved = motion · query (a scale too)
  std::vector<AlignPair> pairs;
  std::vector<bool> wrong;

  // Each query frame paired with its nearest reference frame; relative poses with noise (metres,
  // radians), `wrong_share` of them replaced by random ones.
  // direction_only: the pairs' translations cut to unit length (as an essential matrix gives
  // them); scale: that of the moved run.
  Case(double noise_m, double noise_rad, double wrong_share, bool direction_only = false, double scale = 1) {
    write_synthetic_sequences(synthetic_world(kSyntheticModel), dir.path());
    reference = read_sequence(dir / "reference", {.require_image_files = false});
    query = read_sequence(dir / "query", {.require_image_files = false});
    std::mt19937 random(7);
    motion.transform = random_rotation_pose(random, std::numbers::pi, 50);
    motion.scale = scale;
    moved = query;
    for (Frame& f : moved.frames) f.pose = aligned(motion, *f.pose);
    std::bernoulli_distribution is_wrong(wrong_share);
    for (const Frame& q : query.frames) {
      const Frame* nearest = &reference.frames[0];
      for (const Frame& r : reference.frames)
        if (distance(*r.pose, *q.pose) < distance(*nearest->pose, *q.pose)) nearest = &r;
      Pose relative = transformed(inverse(*nearest->pose), *q.pose);
      const Pose noise = random_rotation_pose(random, noise_rad, noise_m);
      relative = {{relative.t[0] + noise.t[0], relative.t[1] + noise.t[1], relative.t[2] + noise.t[2]},
                  multiply(relative.q, noise.q)};
      wrong.push_back(is_wrong(random));
      if (wrong.back()) relative = random_rotation_pose(random, std::numbers::pi, 5);
      if (direction_only) {
        const double length = std::hypot(relative.t[0], relative.t[1], relative.t[2]);
        for (double& x : relative.t) x /= length;
      }
      pairs.push_back({q.name, nearest->name, relative, direction_only});
    }
  }

  // The worst distance and angle between the aligned query poses and the unmoved ones.
  std::pair<double, double> worst_error(const Alignment& a) const {
    double d = 0, angle = 0;
    for (std::size_t i = 0; i < query.frames.size(); ++i) {
      const Pose back = aligned(a, *moved.frames[i].pose);
      d = std::max(d, distance(back, *query.frames[i].pose));
      angle = std::max(angle, angle_deg(back.q, query.frames[i].pose->q));
    }
    return {d, angle};
  }
};

TEST(Align, RecoversAKnownTransformExactly) {
  const Case c(0, 0, 0);
  const Alignment a = align_trajectories(c.reference, c.moved, c.pairs);
  const auto [d, angle] = c.worst_error(a);
  EXPECT_LT(d, 1e-9);
  EXPECT_LT(angle, 1e-4);  // acos near 1 and the poses' 17 digits
  EXPECT_EQ(a.inliers, static_cast<int>(c.pairs.size()));
}

TEST(Align, RecoversItFromNoisyPairs) {
  const Case c(0.05, 1.0 * std::numbers::pi / 180, 0);
  const Alignment a = align_trajectories(c.reference, c.moved, c.pairs);
  const auto [d, angle] = c.worst_error(a);
  std::printf("[align] noisy pairs (5 cm, 1 degree): worst frame %.3f m, %.3f degrees off; %d of %zu pairs kept\n", d,
              angle, a.inliers, c.pairs.size());
  EXPECT_LT(d, 0.05);
  EXPECT_LT(angle, 1);
}

TEST(Align, RecoversItWithThirtyPercentWrongPairs) {
  const Case c(0.05, 1.0 * std::numbers::pi / 180, 0.3);
  const Alignment a = align_trajectories(c.reference, c.moved, c.pairs);
  const auto [d, angle] = c.worst_error(a);
  int wrong = 0, wrong_kept = 0;
  for (std::size_t j = 0; j < c.pairs.size(); ++j) {
    wrong += c.wrong[j];
    wrong_kept += c.wrong[j] && a.pairs[j].inlier;
  }
  std::printf("[align] %d of %zu pairs wrong, %d of them kept: worst frame %.3f m, %.3f degrees off\n", wrong,
              c.pairs.size(), wrong_kept, d, angle);
  EXPECT_GE(wrong, 20);
  EXPECT_EQ(wrong_kept, 0);
  EXPECT_LT(d, 0.05);
  EXPECT_LT(angle, 1);
}

TEST(Align, RefusesWhatItCannotAlign) {
  const Case c(0, 0, 0);
  std::vector<AlignPair> pairs = c.pairs;
  pairs[3].relative.reset();
  EXPECT_NE(test::error_of([&] { align_trajectories(c.reference, c.moved, pairs); }).find("needs AlignOptions::intrinsics"),
            std::string::npos);
  pairs = {c.pairs[0]};
  pairs[0].reference = "nowhere.png";
  EXPECT_NE(test::error_of([&] { align_trajectories(c.reference, c.moved, pairs); }).find("'nowhere.png' is not in"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { align_trajectories(c.reference, c.moved, std::span(c.pairs).first(1)); })
                .find("no two of the 1 pairs agree"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { align_trajectories(c.reference, c.moved, c.pairs, {.inlier_distance_m = 0}); })
                .find("AlignOptions::inlier_distance_m"),
            std::string::npos);
  test::write_bytes(c.dir / "bad.csv", "query,reference,tx\na,b,1\n");
  EXPECT_NE(test::error_of([&] { read_align_pairs(c.dir / "bad.csv"); }).find("needs all of tx"), std::string::npos);
}

// The moved run also scaled (a monocular trajectory's unknown scale): --similarity recovers it.
TEST(Align, RecoversAKnownScaleWithSimilarity) {
  const Case c(0.05, 1.0 * std::numbers::pi / 180, 0.3, false, 0.37);
  const Alignment a = align_trajectories(c.reference, c.moved, c.pairs, {.similarity = true});
  const auto [d, angle] = c.worst_error(a);
  std::printf("[align] similarity, scale 0.37, 30%% wrong pairs: scale %.4f (1/0.37 = %.4f), worst frame %.3f m, %.3f "
              "degrees off\n",
              a.scale, 1 / 0.37, d, angle);
  EXPECT_NEAR(a.scale * 0.37, 1, 0.01);
  EXPECT_LT(d, 0.05);
  EXPECT_LT(angle, 1);
  // Rigid, the scale stays 1 and the scaled run cannot be fitted within 5 cm.
  const Alignment rigid = align_trajectories(c.reference, c.moved, c.pairs);
  EXPECT_EQ(rigid.scale, 1);
  EXPECT_GT(c.worst_error(rigid).first, 0.5);
}

// Pairs that give only the direction of the query camera (as the essential matrix of an image pair
// does): the translation, and with --similarity the scale, come from the fit across pairs.
TEST(Align, RecoversItFromDirectionsAlone) {
  const Case exact(0, 0, 0, true);
  const auto [exact_d, exact_angle] = exact.worst_error(align_trajectories(exact.reference, exact.moved, exact.pairs));
  EXPECT_LT(exact_d, 1e-6);
  EXPECT_LT(exact_angle, 1e-4);
  const Case c(0.02, 1.0 * std::numbers::pi / 180, 0.3, true, 0.37);
  const Alignment a = align_trajectories(c.reference, c.moved, c.pairs, {.similarity = true});
  const auto [d, angle] = c.worst_error(a);
  int wrong_kept = 0;
  for (std::size_t j = 0; j < c.pairs.size(); ++j) wrong_kept += c.wrong[j] && a.pairs[j].inlier;
  std::printf("[align] directions only, scale 0.37, 30%% wrong pairs: scale %.4f (1/0.37 = %.4f), worst frame %.3f m, "
              "%.3f degrees off, %d wrong pairs kept\n",
              a.scale, 1 / 0.37, d, angle, wrong_kept);
  EXPECT_NEAR(a.scale * 0.37, 1, 0.02);
  EXPECT_LT(d, 0.05);
  EXPECT_LT(angle, 1);
}

// fmloc align, then fmloc eval of the same results on the aligned and on the unmoved query poses.
// The moved query run as a sequence (DIR/moved/poses.csv) and the case's pairs as DIR/pairs.csv,
// for fmloc align; returns the moved run's folder.
fs::path write_moved_run(const Case& c) {
  const fs::path moved = c.dir / "moved";
  fs::create_directories(moved);
  write_poses_csv(moved / "poses.csv", c.moved.frames);
  std::string pairs = "query,reference,tx,ty,tz,qx,qy,qz,qw\n";
  for (const AlignPair& p : c.pairs)
    pairs += fmt::format("{},{},{},{},{},{},{},{},{}\n", p.query, p.reference, p.relative->t[0], p.relative->t[1],
                         p.relative->t[2], p.relative->q[0], p.relative->q[1], p.relative->q[2], p.relative->q[3]);
  test::write_bytes(c.dir / "pairs.csv", pairs);
  return moved;
}

TEST(Align, CommandOutputEvaluatesLikeTheUnmovedTrajectory) {
  const Case c(0.05, 1.0 * std::numbers::pi / 180, 0.3);
  const fs::path moved = write_moved_run(c);
  const std::string map = (c.dir / "map.sqlite").string();
  ASSERT_EQ(test::run_cli({"map", "build", "--model", kSyntheticModel, "--sequence", (c.dir / "reference").string(),
                           "--out", map}).exit_code, 0);
  const auto localized = test::run_cli({"localize", "--map", map, "--sequence", (c.dir / "query").string(), "--out",
                                        (c.dir / "results.csv").string()});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  const auto aligned = test::run_cli({"align", "--reference", (c.dir / "reference").string(), "--query", moved.string(),
                                      "--pairs", (c.dir / "pairs.csv").string(), "--out", (c.dir / "aligned").string()});
  ASSERT_EQ(aligned.exit_code, 0) << aligned.err;
  EXPECT_NE(aligned.out.find("rejected: "), std::string::npos) << aligned.out;
  const std::string report = read_file(c.dir / "aligned" / "alignment.csv");
  EXPECT_TRUE(report.starts_with("query,reference,distance_m,angle_deg,inlier,matches\n")) << report;
  const Map opened = Map::open(map);
  const std::vector<ResultRow> rows = read_results_csv(c.dir / "results.csv");
  const auto evaluated = [&](const fs::path& sequence) {
    return evaluate(opened, rows, read_sequence(sequence, {.require_poses = true, .require_image_files = false})).total;
  };
  const RoomRow unmoved = evaluated(c.dir / "query"), after = evaluated(c.dir / "aligned");
  std::printf("[align] fmloc eval: mean error %.3f m on the unmoved query poses, %.3f m on the aligned ones\n",
              unmoved.mean_error_m, after.mean_error_m);
  EXPECT_NEAR(after.mean_error_m, unmoved.mean_error_m, 0.05);
  EXPECT_NEAR(after.median_error_m, unmoved.median_error_m, 0.05);
  EXPECT_EQ(after.room_detection_pct, unmoved.room_detection_pct);
}

// --out naming the reference folder (by another name too) used to replace the reference's
// poses.csv with the aligned query; either input folder is refused, before anything is written.
TEST(Align, OutputFolderIsNeitherInputFolder) {
  const Case c(0, 0, 0);
  const fs::path moved = write_moved_run(c);
  const std::string reference_poses = read_file(c.dir / "reference" / "poses.csv");
  const std::string query_poses = read_file(moved / "poses.csv");
  fs::create_directory_symlink(c.dir / "reference", c.dir / "link");
  for (const auto& [out, what] : {std::pair{c.dir / "reference", "reference"}, std::pair{c.dir / "link", "reference"},
                                  std::pair{c.dir / "reference" / ".." / "reference", "reference"},
                                  std::pair{moved, "query"}}) {
    const auto run = test::run_cli({"align", "--reference", (c.dir / "reference").string(), "--query", moved.string(),
                                    "--pairs", (c.dir / "pairs.csv").string(), "--out", out.string()});
    EXPECT_EQ(run.exit_code, 1) << out;
    EXPECT_NE(run.err.find(fmt::format("the output folder {} (--out) is the {} folder", out.string(), what)),
              std::string::npos)
        << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
  }
  EXPECT_EQ(read_file(c.dir / "reference" / "poses.csv"), reference_poses);
  EXPECT_EQ(read_file(moved / "poses.csv"), query_poses);
  EXPECT_FALSE(fs::exists(c.dir / "reference" / "alignment.csv"));
  // The library refuses it too; a folder that does not exist yet is fine.
  const Alignment a = align_trajectories(c.reference, c.moved, c.pairs);
  EXPECT_NE(test::error_of([&] { write_aligned_sequence(c.dir / "reference", c.reference, c.moved, a); })
                .find("is the reference folder"),
            std::string::npos);
  write_aligned_sequence(c.dir / "new" / "aligned", c.reference, c.moved, a);
  EXPECT_EQ(read_sequence(c.dir / "new" / "aligned", {.require_poses = true, .require_image_files = false}).frames.size(),
            c.query.frames.size());
}

}  // namespace
}  // namespace fmloc
