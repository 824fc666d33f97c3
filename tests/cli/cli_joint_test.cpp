// End-to-end tests of local, joint and clip-global matching (fmloc localize --mode), external
// local scores (--local-scores) and fmloc eval --compare: on the synthetic world, whose local
// scores come from its simulated local features, and on real photographs with ORB.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>
#include <map>

#include <fmt/format.h>

#include "image/decode.hpp"
#include "fmloc/core.hpp"
#include "io/npy.hpp"
#include "localize/results_file.hpp"
#include "fmloc/sequence.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

// The synthetic world's sequences and map, built once for the suite.
class SyntheticJoint : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    write_synthetic_sequences(synthetic_world(kSyntheticModel), dir_->path());
    const auto built = run_cli({"map", "build", "--model", std::string(kSyntheticModel), "--sequence",
                                reference().string(), "--out", map()});
    ASSERT_EQ(built.exit_code, 0) << built.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  static fs::path reference() { return dir_->path() / "reference"; }
  static fs::path query() { return dir_->path() / "query"; }
  static std::string map() { return (dir_->path() / "map.sqlite").string(); }
  static fs::path file(const std::string& name) { return dir_->path() / name; }

  // RESULTS.csv of localize with the arguments, by query: its references, best first.
  static std::map<std::string, std::vector<std::string>> localize(const std::string& out,
                                                                  std::vector<std::string> extra) {
    std::vector<std::string> args = {"localize", "--map", map(), "--sequence", query().string(), "--out",
                                     file(out).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto result = run_cli(args);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    std::map<std::string, std::vector<std::string>> ranked;
    for (const ResultRow& row : read_results_csv(file(out))) ranked[row.query].push_back(row.reference.value_or(""));
    return ranked;
  }

  static test::TempDir* dir_;
};

test::TempDir* SyntheticJoint::dir_ = nullptr;

TEST_F(SyntheticJoint, JointChoosesTheSemanticOrTheLocalBestMatch) {
  const auto semantic = localize("semantic.csv", {"--mode", "semantic"});
  const auto local = localize("local.csv", {"--mode", "local"});
  const auto joint = localize("joint.csv", {"--mode", "joint"});
  const auto online = localize("online.csv", {"--mode", "joint", "--online"});
  const auto global = localize("global.csv", {"--mode", "clip-global", "--top-n", "3"});
  ASSERT_EQ(joint.size(), 100u);
  int semantic_chosen = 0, local_chosen = 0, online_differs = 0;
  for (const auto& [query, ranking] : joint) {
    ASSERT_EQ(ranking.size(), 5u) << query;
    const std::string& chosen = ranking.front();
    EXPECT_TRUE(chosen == semantic.at(query).front() || chosen == local.at(query).front()) << query;
    semantic_chosen += chosen == semantic.at(query).front();
    local_chosen += chosen == local.at(query).front() && chosen != semantic.at(query).front();
    const std::string& online_chosen = online.at(query).front();
    EXPECT_TRUE(online_chosen == semantic.at(query).front() || online_chosen == local.at(query).front()) << query;
    online_differs += online_chosen != chosen;
    EXPECT_EQ(global.at(query).size(), 3u);
  }
  // Both matches win somewhere on this world.
  EXPECT_GT(semantic_chosen, 0);
  EXPECT_GT(local_chosen, 0);
  std::printf("joint: the semantic match for %d of 100 queries, the local one for %d; --online differs for %d\n",
              semantic_chosen, local_chosen, online_differs);
}

// A score matrix that names, for every query, the reference nearest to its true position: local
// matching with it must pick exactly that one.
struct Oracle {
  std::vector<std::string> queries, references;
  std::vector<int> nearest;  // per query
};

Oracle oracle(const fs::path& query_dir, const fs::path& reference_dir) {
  const Sequence queries = read_sequence(query_dir, {.require_image_files = false});
  const Sequence references = read_sequence(reference_dir, {.require_image_files = false});
  Oracle o;
  for (const Frame& r : references.frames) o.references.push_back(r.name);
  for (const Frame& q : queries.frames) {
    o.queries.push_back(q.name);
    int best = 0;
    for (std::size_t r = 0; r < references.frames.size(); ++r)
      if (translation_distance(*q.pose, *references.frames[r].pose) <
          translation_distance(*q.pose, *references.frames[best].pose))
        best = static_cast<int>(r);
    o.nearest.push_back(best);
  }
  return o;
}

// .npy of float64 in C order, as numpy.save writes it.
std::string npy(const std::vector<double>& values, std::size_t rows, std::size_t cols) {
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(rows) + ", " +
                       std::to_string(cols) + "), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY\x01";
  out += '\0';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
  return out;
}

TEST_F(SyntheticJoint, ExternalScoresReplaceTheBuiltInOnes) {
  const Oracle o = oracle(query(), reference());
  // CSV with the columns in reverse order; .npy in poses.csv order; distances as 1 - score.
  std::string csv = "query";
  for (auto r = o.references.rbegin(); r != o.references.rend(); ++r) csv += "," + *r;
  csv += "\n";
  std::vector<double> scores, distances;
  for (std::size_t q = 0; q < o.queries.size(); ++q) {
    csv += o.queries[q];
    for (int r = static_cast<int>(o.references.size()) - 1; r >= 0; --r) csv += r == o.nearest[q] ? ",7" : ",0.5";
    csv += "\n";
    for (std::size_t r = 0; r < o.references.size(); ++r) {
      scores.push_back(static_cast<int>(r) == o.nearest[q] ? 7 : 0.5);
      distances.push_back(static_cast<int>(r) == o.nearest[q] ? 0.25 : 3);
    }
  }
  test::write_bytes(file("scores.csv"), csv);
  test::write_bytes(file("scores.npy"), npy(scores, o.queries.size(), o.references.size()));
  test::write_bytes(file("distances.npy"), npy(distances, o.queries.size(), o.references.size()));
  for (const auto& extra : std::vector<std::vector<std::string>>{
           {"--local-scores", file("scores.csv").string()},
           {"--local-scores", file("scores.npy").string()},
           {"--local-scores", file("distances.npy").string(), "--local-scores-are-distances"}}) {
    std::vector<std::string> args = {"--mode", "local"};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto ranked = localize("external.csv", args);
    for (std::size_t q = 0; q < o.queries.size(); ++q)
      ASSERT_EQ(ranked.at(o.queries[q]).front(), o.references[o.nearest[q]]) << extra[1] << " " << o.queries[q];
  }

  // eval --compare: every method and the predictions files side by side, in one table.
  std::string predictions = "reference,query\n";
  for (std::size_t q = 0; q < o.queries.size(); ++q) predictions += o.references[o.nearest[q]] + "," + o.queries[q] + "\n";
  test::write_bytes(file("nearest.csv"), predictions);
  const auto compared = run_cli({"eval", "--compare", "--map", map(), "--sequence", query().string(), "--out-dir",
                                 file("compare").string(), "--results", "nearest=" + file("nearest.csv").string()});
  ASSERT_EQ(compared.exit_code, 0) << compared.err;
  std::printf("%s", compared.out.c_str());
  for (const char* method : {"| semantic |", "| local |", "| joint |", "| clip-global |", "| nearest |"})
    EXPECT_NE(compared.out.find(method), std::string::npos) << method;
  EXPECT_NE(compared.out.find("R@10 [%]"), std::string::npos);
  EXPECT_NE(compared.out.find("hallway mean error [m]"), std::string::npos);
  // The oracle's predictions are bold in the mean error column: nothing beats the nearest reference.
  const auto nearest_line = compared.out.substr(compared.out.rfind("| nearest |"));
  EXPECT_EQ(nearest_line.rfind("| nearest | **", 0), 0u) << nearest_line;
  const nlohmann::json json = nlohmann::json::parse(read_file(file("compare") / "compare.json"));
  for (const char* method : {"semantic", "local", "joint", "clip-global", "nearest"}) EXPECT_TRUE(json.contains(method));
}

// Scores of each query's candidates only, as Patch-NetVLAD scores its top 100: the oracle's nearest
// reference and two others per query. The pairs left out are no candidates of local matching.
TEST_F(SyntheticJoint, ScoresOfCandidatesOnly) {
  const Oracle o = oracle(query(), reference());
  const std::size_t n = o.references.size();
  std::string csv = "query,reference,score\n", pairs;
  std::vector<double> negative;  // lower is better, as Patch-NetVLAD's
  std::map<std::string, std::vector<std::string>> listed;
  for (std::size_t q = 0; q < o.queries.size(); ++q)
    for (const std::size_t r : {static_cast<std::size_t>(o.nearest[q]), (o.nearest[q] + 7) % n, (o.nearest[q] + 13) % n}) {
      const bool nearest = static_cast<int>(r) == o.nearest[q];
      csv += fmt::format("{},{},{}\n", o.queries[q], o.references[r], nearest ? 7 : 0.5);
      pairs += o.queries[q] + " " + o.references[r] + "\n";
      negative.push_back(nearest ? -7 : -0.5);
      listed[o.queries[q]].push_back(o.references[r]);
    }
  test::write_bytes(file("candidates.csv"), csv);
  test::write_bytes(file("pairs.txt"), pairs);
  write_npy<double>(file("candidates.npy"), {'f', 8}, {negative.size()}, negative);
  for (const auto& extra : std::vector<std::vector<std::string>>{
           {"--local-scores", file("candidates.csv").string()},
           {"--local-scores", file("candidates.npy").string(), "--local-scores-pairs", file("pairs.txt").string(),
            "--local-scores-order", "lower"}}) {
    std::vector<std::string> args = {"--mode", "local"};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto ranked = localize("candidates.csv.out", args);
    for (std::size_t q = 0; q < o.queries.size(); ++q) {
      const std::vector<std::string>& ranking = ranked.at(o.queries[q]);
      ASSERT_EQ(ranking.front(), o.references[o.nearest[q]]) << extra[1] << " " << o.queries[q];
      // Three listed pairs, so three references of the five asked for: no other is a candidate.
      ASSERT_EQ(ranking.size(), 3u) << o.queries[q];
      for (const std::string& r : ranking)
        EXPECT_NE(std::ranges::find(listed.at(o.queries[q]), r), listed.at(o.queries[q]).end()) << r;
    }
  }
  // The joint rule takes the semantic or the local best match, whichever sums higher; an unlisted
  // semantic best adds nothing to its S_sem.
  const auto semantic = localize("semantic.csv", {"--mode", "semantic"});
  const auto joint = localize("joint.csv", {"--mode", "joint", "--local-scores", file("candidates.csv").string()});
  for (std::size_t q = 0; q < o.queries.size(); ++q) {
    const std::string& chosen = joint.at(o.queries[q]).front();
    EXPECT_TRUE(chosen == semantic.at(o.queries[q]).front() || chosen == o.references[o.nearest[q]]) << o.queries[q];
  }
}

TEST_F(SyntheticJoint, BadScoreFilesFailNamingThem) {
  const auto fails = [&](std::vector<std::string> extra, const std::string& message) {
    std::vector<std::string> args = {"localize", "--map", map(), "--sequence", query().string(), "--out",
                                     file("bad.csv").string(), "--mode", "joint"};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto result = run_cli(args);
    EXPECT_EQ(result.exit_code, 1) << result.err;
    EXPECT_NE(result.err.find(message), std::string::npos) << result.err;
    EXPECT_EQ(std::ranges::count(result.err, '\n'), 1) << result.err;
    EXPECT_FALSE(fs::exists(file("bad.csv")));
  };
  test::write_bytes(file("partial.csv"), "query,ref_0000.png\nquery_0000.png,1\n");
  fails({"--local-scores", file("partial.csv").string()}, "partial.csv");
  test::write_bytes(file("small.npy"), npy({1, 2, 3, 4}, 2, 2));
  fails({"--local-scores", file("small.npy").string()}, "small.npy");
  fails({"--local-scores-are-distances"}, "--local-scores-are-distances needs --local-scores");
  fails({"--local-scores", file("partial.csv").string(), "--local-scores-order", "lower", "--local-scores-are-distances"},
        "--local-scores-order lower and --local-scores-are-distances do not go together");
  fails({"--local-scores-order", "sideways"},
        "--local-scores-order: 'sideways' is not a local score order (higher or lower)");
  fails({"--local-scores-pairs", file("partial.csv").string()}, "--local-scores-pairs needs --local-scores");
  fails({"--mode", "nearest"}, "--mode: 'nearest' is not a match mode (semantic, local, joint, clip-global, netvlad or patchnetvlad)");
}

// A copy of the photograph as a robot might see it again: 80% of it, turned by 6 degrees, 25% darker.
void write_changed_view(const fs::path& photo, const fs::path& out) {
  const Image image = decode_image_file(photo);
  cv::Mat source(image.height, image.width, image.mode == ColorMode::RGB ? CV_8UC3 : CV_8UC1,
                 const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat rgb;
  if (image.mode == ColorMode::RGB)
    rgb = source.clone();
  else
    cv::cvtColor(source, rgb, cv::COLOR_GRAY2RGB);
  const cv::Mat turn = cv::getRotationMatrix2D(cv::Point2f(rgb.cols / 2.0f, rgb.rows / 2.0f), 6, 1);
  cv::Mat turned;
  cv::warpAffine(rgb, turned, turn, rgb.size());
  cv::Mat view = turned(cv::Rect(rgb.cols / 10, rgb.rows / 10, rgb.cols * 8 / 10, rgb.rows * 8 / 10)) * 0.75;
  cv::cvtColor(view, view, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite(out.string(), view));
}

const char* const kPhotos[] = {"pillow_flower.jpg", "pillow_dogs_progressive.jpg", "vpr_q1.jpg", "vpr_q3_portrait.jpg",
                               "pillow_hopper.jpg"};

// Real photographs and ORB: the map keeps each reference's keypoints, and a changed view of a
// photograph finds it by local features.
TEST(CliLocalFeatures, ChangedViewsFindTheirPhotographs) {
  test::TempDir dir;
  const fs::path images = test::clip_testdata() / "images";
  fs::create_directories(dir / "ref");
  fs::create_directories(dir / "query");
  std::string ref_poses = "image,tx,ty,tz,qx,qy,qz,qw\n", query_poses = ref_poses;
  int x = 0;
  for (const char* photo : kPhotos) {
    test::copy_file(images / photo, dir / "ref" / photo);
    ref_poses += std::string(photo) + "," + std::to_string(x) + ",0,0,0,0,0,1\n";
    const std::string name = "crop_" + fs::path(photo).stem().string() + ".png";
    write_changed_view(images / photo, dir / "query" / name);
    query_poses += name + "," + std::to_string(x++) + ",0,0,0,0,0,1\n";
  }
  test::write_bytes(dir / "ref" / "poses.csv", ref_poses);
  test::write_bytes(dir / "query" / "poses.csv", query_poses);
  const std::string map = (dir / "map.sqlite").string();
  const std::string model = (test::clip_testdata() / "tiny-a").string();

  // Without local features the map cannot verify; building again adds them to the described frames.
  ASSERT_EQ(run_cli({"map", "build", "--model", model, "--sequence", (dir / "ref").string(), "--out", map,
                     "--no-local-features"})
                .exit_code,
            0);
  const std::vector<std::string> localize_local = {"localize", "--map", map, "--sequence", (dir / "query").string(),
                                                   "--out", (dir / "local.csv").string(), "--mode", "local"};
  const auto refused = run_cli(localize_local);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find(map + ": 5 of 5 frames have no local features"), std::string::npos) << refused.err;
  const auto rebuilt = run_cli({"map", "build", "--model", model, "--sequence", (dir / "ref").string(), "--out", map});
  ASSERT_EQ(rebuilt.exit_code, 0) << rebuilt.err;
  EXPECT_NE(rebuilt.err.find("5 already described"), std::string::npos) << rebuilt.err;
  const auto info = run_cli({"map", "info", map});
  EXPECT_NE(info.out.find("local features 5 of 5 frames"), std::string::npos) << info.out;

  const auto localized = run_cli(localize_local);
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  for (const ResultRow& row : read_results_csv(dir / "local.csv")) {
    if (row.rank != 1) continue;
    EXPECT_EQ("crop_" + fs::path(*row.reference).stem().string() + ".png", row.query);
    EXPECT_GT(row.score, 10) << row.query;  // RANSAC inliers
  }
  const auto compared = run_cli({"eval", "--compare", "--map", map, "--sequence", (dir / "query").string(),
                                 "--out-dir", (dir / "compare").string(), "--recall-n", "1"});
  ASSERT_EQ(compared.exit_code, 0) << compared.err;
  const std::string local_line = compared.out.substr(compared.out.rfind("| local |"));
  EXPECT_EQ(local_line.substr(0, local_line.find('\n')), "| local | **0.00** | **0.00** | - | **100.0** |")
      << compared.out;
}

// The VPR-datasets layout: database/ and queries/ with UTM positions in the names, 100 m apart, and
// Recall@N at 25 m by default.
TEST(CliLocalFeatures, CompareOnAVprDatasetsFolder) {
  test::TempDir dir;
  const fs::path images = test::clip_testdata() / "images";
  fs::create_directories(dir / "database");
  fs::create_directories(dir / "queries");
  double east = 543256.96;
  for (const char* photo : kPhotos) {
    const std::string stem = fs::path(photo).stem().string();
    test::copy_file(images / photo, dir / "database" / fmt::format("@{:.2f}@4180019.62@10@S@37.75802@-122.51009@{}@@@@@@@@.jpg", east, stem));
    write_changed_view(images / photo,
                       dir / "queries" / fmt::format("@{:.2f}@4180030.00@10@S@37.75812@-122.51009@{}@@@@@@@@.png", east + 4, stem));
    east += 100;
  }
  const std::string map = (dir / "map.sqlite").string();
  const auto built = run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(), "--sequence",
                              (dir / "database").string(), "--out", map});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const auto compared = run_cli({"eval", "--compare", "--map", map, "--sequence", (dir / "queries").string(),
                                 "--out-dir", (dir / "compare").string()});
  ASSERT_EQ(compared.exit_code, 0) << compared.err;
  std::printf("%s", compared.out.c_str());
  EXPECT_NE(compared.out.find("| R@1 [%] | R@5 [%] | R@10 [%] | R@20 [%] |"), std::string::npos) << compared.out;
  EXPECT_NE(compared.out.find("within 25.00 m"), std::string::npos) << compared.out;
  for (const char* method : {"| semantic |", "| joint |", "| clip-global |"})
    EXPECT_NE(compared.out.find(method), std::string::npos) << method;
  // Each query is 11 m from its photograph and 100 m from the others: ORB finds every one.
  const std::string local_line = compared.out.substr(compared.out.rfind("| local |"));
  EXPECT_EQ(local_line.substr(0, local_line.find('\n')),
            "| local | **11.12** | **11.12** | - | **100.0** | **100.0** | **100.0** | **100.0** |")
      << compared.out;
}

}  // namespace
}  // namespace fmloc
