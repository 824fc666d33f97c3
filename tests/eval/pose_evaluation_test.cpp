// 6-DoF evaluation of pose estimates (hloc's poses), on hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "eval/results_evaluation.hpp"
#include "fmloc/metrics.hpp"
#include "fmloc/results.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

constexpr double kS = 0.7071067811865476;  // sin 45 degrees

Frame query(const std::string& name, std::array<double, 3> t, std::array<double, 4> q, const std::string& room) {
  return {name, name, Pose{t, q}, room};
}

// hloc's localize_sfm.py writes cam_from_world per query (utils/io.py write_poses: name, qw qx qy
// qz, tx ty tz, each str(numpy.float64)). The ground truth, camera-to-world:
//   qa (hall): at (1, 2, 3), 90 degrees about z   hloc: R^T = -90 about z, t = -R^T (1, 2, 3) = (-2, 1, -3)
//                                                 exact: 0 m, 0 degrees
//   qb (hall): at the origin, identity            hloc: 90 degrees about x (w, x = cos 45, sin 45), t = (0, 0, 1)
//                                                 estimate: R^T = -90 about x, -R^T t = (0, -1, 0): 1 m, 90 degrees
//   qc (lab):  at (10, 0, 0), identity            hloc: -4 degrees about z, t = -R (10.4, 0, 0)
//                                                 estimate: at (10.4, 0, 0), 4 degrees about z: 0.4 m, 4 degrees
//   qd (lab):  no line (hloc failed it)           a failure in every pose recall
ResultsFile hloc_results(const test::TempDir& dir) {
  test::write_bytes(dir / "results.txt",
                    "qa.jpg 0.7071067811865476 0.0 0.0 -0.7071067811865476 -2.0 1.0 -3.0\n"
                    "qb.jpg 0.7071067811865476 0.7071067811865476 0.0 0.0 0.0 0.0 1.0\n"
                    "qc.jpg 0.9993908270190958 0.0 0.0 -0.03489949670250097 -10.374666122702171 0.7254673269389031 0.0\n");
  return read_results(dir / "results.txt");
}

Sequence hloc_queries(SequenceLayout layout) {
  return {"/data/query",
          {query("qa.jpg", {1, 2, 3}, {0, 0, kS, kS}, "hall"), query("qb.jpg", {0, 0, 0}, {0, 0, 0, 1}, "hall"),
           query("qc.jpg", {10, 0, 0}, {0, 0, 0, 1}, "lab"), query("qd.jpg", {0, 5, 0}, {0, 0, 0, 1}, "lab")},
          layout};
}

TEST(PoseEvaluation, HlocPosesAgainstHandComputedErrors) {
  test::TempDir dir;
  const EvalResult result =
      evaluate_results({}, hloc_results(dir).rows, hloc_queries(SequenceLayout::PosesCsv), "results.txt", {});
  EXPECT_TRUE(result.rotation_evaluated);
  ASSERT_TRUE(result.total.pose);
  const PoseErrors& total = *result.total.pose;
  EXPECT_EQ(total.estimated, 3);
  EXPECT_NEAR(total.mean_translation_m, 1.4 / 3, 1e-9);
  EXPECT_NEAR(total.median_translation_m, 0.4, 1e-9);
  EXPECT_NEAR(total.mean_rotation_deg, 94.0 / 3, 1e-9);
  EXPECT_NEAR(total.median_rotation_deg, 4, 1e-9);
  // (0.25 m, 2 deg): qa; (0.5 m, 5 deg): qa, qc; (5 m, 10 deg): qa, qc (qb is 90 degrees off); of 4.
  EXPECT_EQ(total.recall_pct, (std::vector<double>{25, 50, 50}));
  ASSERT_EQ(result.rooms.size(), 2u);
  const PoseErrors& hall = *result.rooms[0].pose;
  EXPECT_NEAR(hall.mean_translation_m, 0.5, 1e-9);
  EXPECT_NEAR(hall.mean_rotation_deg, 45, 1e-9);
  EXPECT_EQ(hall.recall_pct, (std::vector<double>{50, 50, 50}));
  const PoseErrors& lab = *result.rooms[1].pose;
  EXPECT_EQ(lab.estimated, 1);
  EXPECT_NEAR(lab.median_rotation_deg, 4, 1e-9);
  EXPECT_EQ(lab.recall_pct, (std::vector<double>{0, 50, 50}));
  // The paper's table: these results match no reference.
  EXPECT_EQ(result.total.localized, 0);

  const nlohmann::json json = nlohmann::json::parse(to_json(result));
  const nlohmann::json& row = json["rows"].back();
  EXPECT_NEAR(row["pose_translation_error_m"]["median"].get<double>(), 0.4, 1e-9);
  EXPECT_NEAR(row["pose_rotation_error_deg"]["mean"].get<double>(), 94.0 / 3, 1e-9);
  EXPECT_EQ(row["pose_recall_pct"], nlohmann::json::parse("[25.0, 50.0, 50.0]"));
  EXPECT_EQ(json["options"]["pose_recall_thresholds"][0], nlohmann::json::parse(R"({"translation_m": 0.25, "rotation_deg": 2.0})"));
  const std::string markdown = to_markdown(result, "hloc");
  EXPECT_NE(markdown.find("#### Error to the matched reference (the paper's)"), std::string::npos) << markdown;
  EXPECT_NE(markdown.find("| total | 4 | 3 | 0.47 | 0.40 | 31.33 | 4.00 | 25.0 | 50.0 | 50.0 |"), std::string::npos)
      << markdown;
  EXPECT_NE(to_csv(result).find(",pose_recall_0.25m_2deg_pct,"), std::string::npos);
}

TEST(PoseEvaluation, ThresholdsAreStrict) {
  // An estimate exactly 0.5 m and 2 degrees off is within (5 m, 10 deg) only: 0.5 < 0.5 fails.
  const double half = 1.0 * M_PI / 180;  // half of 2 degrees
  const EvalQuery q{{{0, 0, 0}, "", std::array<double, 4>{0, 0, 0, 1}}, {}, Pose{{0.5, 0, 0}, {0, 0, std::sin(half), std::cos(half)}}};
  const EvalResult result = evaluate(std::vector<EvalQuery>{q}, {}, {});
  ASSERT_TRUE(result.total.pose);
  EXPECT_NEAR(result.total.pose->mean_rotation_deg, 2, 1e-12);
  EXPECT_EQ(result.total.pose->recall_pct, (std::vector<double>{0, 0, 100}));
}

TEST(PoseEvaluation, NoOrientationInTheGroundTruthNoRotation) {
  test::TempDir dir;
  const EvalResult result =
      evaluate_results({}, hloc_results(dir).rows, hloc_queries(SequenceLayout::VprDatasets), "results.txt", {});
  EXPECT_FALSE(result.rotation_evaluated);
  EXPECT_TRUE(std::isnan(result.total.pose->mean_rotation_deg));
  // Translation alone: qa (0 m), qc (0.4 m) within 0.5 m; qb (1 m) within 5 m too.
  EXPECT_EQ(result.total.pose->recall_pct, (std::vector<double>{25, 50, 75}));
  const nlohmann::json json = nlohmann::json::parse(to_json(result));
  EXPECT_FALSE(json["rows"].back().contains("pose_rotation_error_deg"));
  EXPECT_EQ(json["options"]["rotation_evaluated"], false);
  EXPECT_NE(to_markdown(result, "").find("The ground truth has no orientation (VPR layout): rotation errors are not "
                                         "reported"),
            std::string::npos);
}

TEST(PoseEvaluation, WithoutEstimatesNothingIsAdded) {
  const EvalQuery q{{{0, 0, 0}, "", std::array<double, 4>{0, 0, 0, 1}}, {0}};
  const EvalResult result = evaluate(std::vector<EvalQuery>{q}, std::vector<EvalFrame>{{{1, 0, 0}, ""}}, {});
  EXPECT_FALSE(result.total.pose);
  EXPECT_EQ(to_markdown(result, "").find("####"), std::string::npos);
  EXPECT_EQ(to_json(result).find("pose"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
