// The image step of fmloc align on real photographs of the test data with known synthetic motion:
// each photo is the reference camera's view of a scene, the query camera's view is rendered with
// the plane-induced homography H = K (R + t nᵀ / d) K⁻¹ of each plane of the scene, and the
// essential matrix must give back R and the direction of t. A single plane makes the essential
// matrix ambiguous (two motions explain every match), so the scenes are two planes meeting like
// the corner of a room. Then automatic pairs and the whole alignment, through the API and fmloc align.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>
#include <random>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fmloc/align.hpp"
#include "fmloc/core.hpp"
#include "fmloc/sequence.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = std::numbers::pi;
const CameraIntrinsics kCamera{520, 520, 320, 240};  // of the 640x480 views
const cv::Matx33d kK(520, 0, 320, 0, 520, 240, 0, 0, 1);

cv::Matx33d rotation(const cv::Vec3d& axis_angle) {
  cv::Matx33d r;
  cv::Rodrigues(axis_angle, r);
  return r;
}
std::array<double, 4> quaternion(const cv::Matx33d& r) {  // of a rotation matrix, w >= 0
  cv::Vec3d v;
  cv::Rodrigues(r, v);
  const double angle = cv::norm(v);
  if (angle == 0) return {0, 0, 0, 1};
  const double s = std::sin(angle / 2) / angle;
  return {v[0] * s, v[1] * s, v[2] * s, std::cos(angle / 2)};
}
cv::Matx33d rotation_of(const Pose& p) {
  const double x = p.q[0], y = p.q[1], z = p.q[2], w = p.q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
          2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
          2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
}
double angle_deg(const cv::Matx33d& a, const cv::Matx33d& b) {
  const cv::Matx33d d = a.t() * b;
  return std::acos(std::clamp((d(0, 0) + d(1, 1) + d(2, 2) - 1) / 2, -1.0, 1.0)) * 180 / kPi;
}
double angle_deg(const cv::Vec3d& a, const cv::Vec3d& b) {
  return std::acos(std::clamp(a.dot(b) / (cv::norm(a) * cv::norm(b)), -1.0, 1.0)) * 180 / kPi;
}

// A shared photo as a 640x480 view (centre-cropped to 4:3 first).
cv::Mat view_of(const std::string& name) {
  const cv::Mat photo = cv::imread((test::clip_testdata() / "images" / name).string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(photo.empty()) << name;
  const int width = std::min(photo.cols, photo.rows * 4 / 3), height = width * 3 / 4;
  cv::Mat view;
  cv::resize(photo(cv::Rect((photo.cols - width) / 2, (photo.rows - height) / 2, width, height)), view, {640, 480}, 0, 0,
             cv::INTER_AREA);
  return view;
}

// The query camera's view (points x_q = R x_ref + t) of the reference view painted on planes:
// the left half of the reference image on the plane nᵀx = d with n tilted by +tilt about the
// vertical axis, the right half on the one tilted by -tilt (tilt 0: one plane), both through
// the optical axis at depth `depth`.
cv::Mat render(const cv::Mat& reference, const cv::Matx33d& r, const cv::Vec3d& t, double tilt_rad, double depth) {
  cv::Mat out(reference.size(), reference.type(), cv::Scalar::all(0));
  for (const int side : {-1, 1}) {
    const cv::Vec3d n(side * std::sin(tilt_rad), 0, std::cos(tilt_rad));
    const double d = depth * std::cos(tilt_rad);
    const cv::Matx33d h = kK * (r + t * n.t() * (1 / d)) * kK.inv();
    cv::Mat half(reference.size(), CV_8UC1, cv::Scalar(0));
    half(side < 0 ? cv::Rect(0, 0, 320, 480) : cv::Rect(320, 0, 320, 480)).setTo(255);
    cv::Mat warped, mask;
    cv::warpPerspective(reference, warped, cv::Mat(h), reference.size(), cv::INTER_LINEAR);
    cv::warpPerspective(half, mask, cv::Mat(h), reference.size(), cv::INTER_NEAREST);
    warped.copyTo(out, mask);
  }
  return out;
}

ImageInput input_of(const cv::Mat& bgr, const std::string& name) {
  return ImageInput(ImageView{bgr.data, bgr.cols, bgr.rows, bgr.step, PixelFormat::BGR8}, name);
}

// The motion between two views: the query camera's pose in the reference camera's frame is
// (Rᵀ, -Rᵀ t) for x_q = R x_ref + t.
struct Motion {
  cv::Matx33d r;
  cv::Vec3d t;
  cv::Matx33d relative_r() const { return r.t(); }
  cv::Vec3d relative_t() const { return -(r.t() * t); }
};

TEST(AlignImages, EssentialMatrixRecoversAKnownMotionOfAPhoto) {
  const cv::Mat reference = view_of("vpr_q1.jpg");
  const Motion motion{rotation({0.02, -0.09, 0.03}), {-0.45, 0.05, 0.08}};
  for (const double tilt_deg : {0.0, 35.0}) {
    const cv::Mat query = render(reference, motion.r, motion.t, tilt_deg * kPi / 180, 4.0);
    const auto estimate = estimate_relative_pose(input_of(query, "query"), input_of(reference, "reference"), kCamera);
    if (!estimate && tilt_deg == 0) {
      std::printf("[align] one plane (vpr_q1.jpg): no essential matrix\n");
      continue;
    }
    ASSERT_TRUE(estimate) << "tilt " << tilt_deg;
    const Pose& p = estimate->relative;
    const double rotation_error = angle_deg(rotation_of(p), motion.relative_r());
    const double direction_error = angle_deg(cv::Vec3d(p.t[0], p.t[1], p.t[2]), motion.relative_t());
    std::printf("[align] %s (vpr_q1.jpg, 5.6 degrees, 0.46 m at 4 m): %d inliers, rotation %.3f degrees off, "
                "direction %.3f degrees off\n",
                tilt_deg == 0 ? "one plane" : "two planes", estimate->inliers, rotation_error, direction_error);
    if (tilt_deg == 0) continue;  // a plane: reported, not required (see above)
    EXPECT_GT(estimate->inliers, 100);
    EXPECT_LT(rotation_error, 1.5);
    EXPECT_LT(direction_error, 5.0);
  }
  // Unrelated photos give no pose.
  EXPECT_FALSE(estimate_relative_pose(input_of(view_of("pillow_flower.jpg"), "flower"), input_of(reference, "reference"),
                                      kCamera));
}

// Places of the tests' photos: each a reference view and a query view rendered under a known motion
// of the query camera, the reference cameras at known poses, the query run in another frame
// (moved by a random similarity).
struct Places {
  test::TempDir dir;
  Sequence reference, query;
  std::vector<Pose> truth;  // each query camera in the reference frame
  Alignment motion;         // query-run poses = motion · truth

  explicit Places(double scale) {
    const std::string photos[] = {"vpr_q1.jpg", "pillow_flower.jpg", "vpr_q3_portrait.jpg", "pillow_dogs_progressive.jpg"};
    std::mt19937 random(3);
    std::uniform_real_distribution<double> u(-1, 1);
    motion.transform = {{12, -4, 2}, quaternion(rotation({0.3, 1.9, -0.4}))};
    motion.scale = scale;
    fs::create_directories(dir / "reference");
    fs::create_directories(dir / "query");
    std::string reference_csv = "image,tx,ty,tz,qx,qy,qz,qw\n", query_csv = reference_csv;
    for (std::size_t i = 0; i < std::size(photos); ++i) {
      const cv::Mat view = view_of(photos[i]);
      const Motion m{rotation({0.03 * u(random), 0.1 * u(random), 0.03 * u(random)}),
                     {0.5 * u(random), 0.1 * u(random), 0.3 * u(random)}};
      const cv::Mat rendered = render(view, m.r, m.t, 35 * kPi / 180, 4.0);
      const std::string name = fmt::format("place{}.png", i);
      cv::imwrite((dir / "reference" / name).string(), view);
      cv::imwrite((dir / "query" / name).string(), rendered);
      // Reference cameras 3 m apart, facing different ways, so that the pairs' rays are not parallel.
      const cv::Matx33d r_ref = rotation({0, 1.2 * double(i), 0.1 * u(random)});
      const cv::Vec3d c_ref(3.0 * double(i), 0.2 * u(random), 1.5 * u(random));
      const cv::Matx33d r_q = r_ref * m.relative_r();
      const cv::Vec3d c_q = r_ref * m.relative_t() + c_ref;
      const Pose ref{{c_ref[0], c_ref[1], c_ref[2]}, quaternion(r_ref)};
      truth.push_back({{c_q[0], c_q[1], c_q[2]}, quaternion(r_q)});
      const Pose moved = aligned(motion, truth.back());
      const auto row = [&](const Pose& p) {
        return fmt::format("{},{},{},{},{},{},{},{}\n", name, p.t[0], p.t[1], p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
      };
      reference_csv += row(ref);
      query_csv += row(moved);
    }
    test::write_bytes(dir / "reference" / "poses.csv", reference_csv);
    test::write_bytes(dir / "query" / "poses.csv", query_csv);
    reference = read_sequence(dir / "reference", {.require_poses = true});
    query = read_sequence(dir / "query", {.require_poses = true});
  }

  // The worst distance and angle of the poses (aligned query-run poses) from the truth.
  std::pair<double, double> worst_error(const std::vector<Pose>& poses) const {
    double d = 0, angle = 0;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      d = std::max(d, std::hypot(poses[i].t[0] - truth[i].t[0], poses[i].t[1] - truth[i].t[1], poses[i].t[2] - truth[i].t[2]));
      angle = std::max(angle, angle_deg(rotation_of(poses[i]), rotation_of(truth[i])));
    }
    return {d, angle};
  }
};

// The pair search reports its two steps through AlignOptions::on_progress, as the rest of the
// library does, and a false from it (Ctrl-C in the command line) stops the search with Cancelled.
TEST(AlignImages, PairSearchReportsProgressAndStopsWhenAsked) {
  const Places places(0.4);
  const int images = int(places.reference.frames.size() + places.query.frames.size());
  const int queries = int(places.query.frames.size());
  std::vector<Progress> seen;
  AlignOptions options{.intrinsics = kCamera, .similarity = true};
  options.on_progress = [&](const Progress& p) {
    seen.push_back(p);
    return true;
  };
  const std::vector<AlignPair> with_progress = find_align_pairs(places.reference, places.query, options);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front().step, Progress::Step::LocalFeatures);
  EXPECT_EQ(seen.back().step, Progress::Step::Verify);
  EXPECT_EQ(seen.back().done, queries);
  EXPECT_EQ(seen.back().total, queries);
  const auto features_done = std::ranges::find_if(seen, [](const Progress& p) { return p.step == Progress::Step::Verify; });
  ASSERT_NE(features_done, seen.begin());
  EXPECT_EQ(std::prev(features_done)->done, images);
  EXPECT_EQ(std::prev(features_done)->total, images);
  const std::vector<AlignPair> without = find_align_pairs(places.reference, places.query, {.intrinsics = kCamera});
  ASSERT_EQ(with_progress.size(), without.size());
  for (std::size_t i = 0; i < without.size(); ++i) {
    EXPECT_EQ(with_progress[i].query, without[i].query);
    EXPECT_EQ(with_progress[i].reference, without[i].reference);
  }

  int calls = 0;
  options.on_progress = [&](const Progress&) { return ++calls < 1; };  // stop at the first report
  EXPECT_THROW(find_align_pairs(places.reference, places.query, options), Cancelled);
  EXPECT_EQ(calls, 1);
}

TEST(AlignImages, FindsPairsAndAlignsFromTheImagesAlone) {
  const Places places(0.4);
  AlignOptions options{.intrinsics = kCamera, .similarity = true};
  const std::vector<AlignPair> pairs = find_align_pairs(places.reference, places.query, options);
  ASSERT_EQ(pairs.size(), places.query.frames.size());
  for (const AlignPair& p : pairs) {
    EXPECT_EQ(p.query, p.reference);  // each rendered view with its own photo
    EXPECT_FALSE(p.relative);
  }
  const Alignment a = align_trajectories(places.reference, places.query, pairs, options);
  std::vector<Pose> poses;
  for (const Frame& f : places.query.frames) poses.push_back(aligned(a, *f.pose));
  const auto [d, angle] = places.worst_error(poses);
  std::printf("[align] 4 photo places, images only, similarity (query run at scale 0.4): scale %.4f (1/0.4 = 2.5), "
              "worst camera %.3f m, %.3f degrees off; essential-matrix inliers",
              a.scale, d, angle);
  for (const PairResidual& p : a.pairs) std::printf(" %d (%.3f m, %.2f degrees)", p.matches, p.distance_m, p.angle_deg);
  std::printf("\n");
  // The flower photo's essential matrix comes out 13 degrees off: RANSAC rejects that pair and
  // fits the other three.
  EXPECT_GE(a.inliers, 3);
  EXPECT_NEAR(a.scale * 0.4, 1, 0.02);
  EXPECT_LT(d, 0.15);
  EXPECT_LT(angle, 1.5);
  // Without the intrinsics, image pairs are refused.
  EXPECT_NE(test::error_of([&] { align_trajectories(places.reference, places.query, pairs); })
                .find("needs AlignOptions::intrinsics"),
            std::string::npos);
}

TEST(AlignImages, CommandAlignsFromTheImagesAndLinksThem) {
  const Places places(1.0);
  const fs::path out = places.dir / "aligned";
  const auto run = test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                                  (places.dir / "query").string(), "--intrinsics", "520,520,320,240", "--out",
                                  out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.out.find("4 of 4 pairs agree") != std::string::npos ||
              run.out.find("3 of 4 pairs agree") != std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("scale 1\n"), std::string::npos) << run.out;
  // A sequence whose images are the originals (links), with the poses in the reference frame.
  const Sequence result = read_sequence(out, {.require_poses = true, .require_image_files = true});
  ASSERT_EQ(result.frames.size(), 4u);
  std::vector<Pose> poses;
  for (const Frame& f : result.frames) {
    EXPECT_EQ(fs::canonical(f.image), fs::canonical(places.dir / "query" / f.name));
    poses.push_back(*f.pose);
  }
  const auto [d, angle] = places.worst_error(poses);
  EXPECT_LT(d, 0.15);
  EXPECT_LT(angle, 1.5);
  EXPECT_TRUE(read_file(out / "alignment.csv").starts_with("query,reference,distance_m,angle_deg,inlier,matches\n"));
  // Again into the same folder: the links are replaced.
  EXPECT_EQ(test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                           (places.dir / "query").string(), "--intrinsics", "520,520,320,240", "--out", out.string()})
                .exit_code,
            0);

  // Refusals: image pairs without --intrinsics, bad intrinsics, the query folder as --out.
  test::write_bytes(places.dir / "pairs.csv", "query,reference\nplace0.png,place0.png\nplace1.png,place1.png\n");
  const auto no_intrinsics = test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                                            (places.dir / "query").string(), "--pairs",
                                            (places.dir / "pairs.csv").string(), "--out", out.string()});
  EXPECT_NE(no_intrinsics.exit_code, 0);
  EXPECT_NE(no_intrinsics.err.find("needs --intrinsics"), std::string::npos) << no_intrinsics.err;
  const auto automatic = test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                                        (places.dir / "query").string(), "--out", out.string()});
  EXPECT_NE(automatic.exit_code, 0);
  EXPECT_NE(automatic.err.find("need --intrinsics"), std::string::npos) << automatic.err;
  for (const std::string bad : {"520,520,320", "520,0,320,240", "a,b,c,d", "520,520,320,240,1"}) {
    const auto r = test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                                  (places.dir / "query").string(), "--intrinsics", bad, "--out", out.string()});
    EXPECT_NE(r.exit_code, 0) << bad;
    EXPECT_NE(r.err.find("--intrinsics"), std::string::npos) << bad << ": " << r.err;
  }
  const auto none_found = test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                                         (places.dir / "query").string(), "--intrinsics", "520,520,320,240",
                                         "--min-inliers", "100000", "--out", out.string()});
  EXPECT_NE(none_found.exit_code, 0);
  EXPECT_NE(none_found.err.find("no query image has a reference image with 100000 local-feature inliers"),
            std::string::npos)
      << none_found.err;
  const auto onto_query = test::run_cli({"align", "--reference", (places.dir / "reference").string(), "--query",
                                         (places.dir / "query").string(), "--intrinsics", "520,520,320,240", "--out",
                                         (places.dir / "query").string()});
  EXPECT_NE(onto_query.exit_code, 0);
  EXPECT_NE(onto_query.err.find("is the query folder"), std::string::npos) << onto_query.err;
}

}  // namespace
}  // namespace fmloc
