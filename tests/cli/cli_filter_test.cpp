// End-to-end tests of sequence filtering (fmloc localize --filter, fmloc eval --compare --filter)
// on the synthetic world: the results file's format, the online filter's causality, the order of
// the frames, and the errors for options and sequences the filter cannot take.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "fmloc/evaluation.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/results.hpp"
#include "fmloc/sequence.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

class FilterCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    write_synthetic_sequences(synthetic_world(kSyntheticModel), dir_->path());
    const auto built = run_cli({"map", "build", "--model", std::string(kSyntheticModel), "--sequence",
                                (dir_->path() / "reference").string(), "--out", map()});
    ASSERT_EQ(built.exit_code, 0) << built.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  static std::string map() { return (dir_->path() / "map.sqlite").string(); }
  static fs::path query() { return dir_->path() / "query"; }
  static fs::path file(const std::string& name) { return dir_->path() / name; }

  // localize on `sequence` with the extra arguments; the rows of its results file.
  static std::vector<ResultRow> localize(const fs::path& sequence, const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> args = {"localize", "--map", map(), "--sequence", sequence.string(), "--out", file(out).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto result = run_cli(args);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    return result.exit_code == 0 ? read_results_csv(file(out)) : std::vector<ResultRow>{};
  }

  // The first `count` frames of the query run, in their order, as a sequence of their own.
  static fs::path first_queries(std::size_t count, const std::string& name) {
    const Sequence all = read_sequence(query(), {.require_image_files = false});
    const fs::path dir = file(name);
    fs::create_directories(dir);
    write_poses_csv(dir / "poses.csv", std::span(all.frames).first(count));
    return dir;
  }

  static test::TempDir* dir_;
};

test::TempDir* FilterCli::dir_ = nullptr;

TEST_F(FilterCli, ScoresArePosteriorsRankedByProbability) {
  for (const std::string filter : {"hmm", "hmm-smooth"}) {
    const std::vector<ResultRow> rows = localize(query(), filter + ".csv", {"--filter", filter, "--top-n", "4"});
    ASSERT_EQ(rows.size(), 400u) << filter;
    std::map<std::string, double> total;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      ASSERT_TRUE(rows[i].reference) << filter << " " << rows[i].query;
      EXPECT_EQ(rows[i].rank, static_cast<int>(i % 4) + 1);
      EXPECT_GT(rows[i].score, 0);
      EXPECT_LE(rows[i].score, 1);
      if (rows[i].rank > 1) EXPECT_LE(rows[i].score, rows[i - 1].score) << filter << " " << rows[i].query;
      total[rows[i].query] += rows[i].score;
      EXPECT_TRUE(rows[i].pose.has_value());
    }
    ASSERT_EQ(total.size(), 100u);
    for (const auto& [q, p] : total) EXPECT_LE(p, 1 + 1e-9) << q;
  }
}

TEST_F(FilterCli, MinScoreAppliesToThePosterior) {
  const std::vector<ResultRow> rows = localize(query(), "min.csv", {"--filter", "hmm", "--top-n", "1", "--min-score", "0.5"});
  const std::vector<ResultRow> all = localize(query(), "all.csv", {"--filter", "hmm", "--top-n", "1"});
  ASSERT_EQ(rows.size(), all.size());
  int unknown = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].reference.has_value(), all[i].score >= 0.5) << rows[i].query;
    unknown += !rows[i].reference;
  }
  EXPECT_GT(unknown, 0);
  EXPECT_LT(unknown, 100);
}

// The forward filter is online: a frame's result does not depend on the frames after it. Smoothing
// uses them.
TEST_F(FilterCli, TheForwardFilterUsesOnlyEarlierFrames) {
  const fs::path half = first_queries(50, "half");
  for (const std::string mode : {"semantic", "local", "joint", "clip-global"}) {
    const std::vector<std::string> options = {"--filter", "hmm", "--top-n", "1", "--online", "--mode", mode};
    const std::vector<ResultRow> whole = localize(query(), "whole.csv", options), part = localize(half, "part.csv", options);
    ASSERT_EQ(part.size(), 50u) << mode;
    for (std::size_t i = 0; i < part.size(); ++i) {
      EXPECT_EQ(part[i].reference, whole[i].reference) << mode << " " << part[i].query;
      EXPECT_DOUBLE_EQ(part[i].score, whole[i].score) << mode << " " << part[i].query;
    }
  }
  const std::vector<ResultRow> whole = localize(query(), "whole.csv", {"--filter", "hmm-smooth", "--top-n", "1"}),
                               part = localize(half, "part.csv", {"--filter", "hmm-smooth", "--top-n", "1"});
  int differ = 0;
  for (std::size_t i = 0; i < part.size(); ++i) differ += part[i].score != whole[i].score;
  EXPECT_GT(differ, 0) << "smoothing looks ahead";
}

// The frames are filtered in time order whatever the file's order; the rows keep the file's.
TEST_F(FilterCli, FramesGoInTimeOrderAndRowsInTheFilesOrder) {
  const Sequence all = read_sequence(query(), {.require_image_files = false});
  const fs::path tum = file("tum"), shuffled = file("tum-shuffled");
  for (const fs::path& dir : {tum, shuffled}) fs::create_directories(dir);
  std::string rgb, reversed;
  for (std::size_t i = 0; i < all.frames.size(); ++i) {
    const std::string line = std::to_string(1000 + i) + ".5 " + all.frames[i].name + "\n";
    rgb += line;
    reversed = line + reversed;
  }
  test::write_bytes(tum / "rgb.txt", rgb);
  test::write_bytes(shuffled / "rgb.txt", reversed);
  const std::vector<ResultRow> in_order = localize(tum, "tum.csv", {"--filter", "hmm", "--top-n", "1"}),
                               backwards = localize(shuffled, "shuffled.csv", {"--filter", "hmm", "--top-n", "1"});
  ASSERT_EQ(in_order.size(), 100u);
  ASSERT_EQ(backwards.size(), 100u);
  for (std::size_t i = 0; i < 100; ++i) {
    const ResultRow& row = backwards[99 - i];
    EXPECT_EQ(row.query, in_order[i].query);
    EXPECT_EQ(row.reference, in_order[i].reference) << row.query;
    EXPECT_DOUBLE_EQ(row.score, in_order[i].score) << row.query;
  }
}

// --filter-motion auto: the map's median step between consecutive references, which localize
// prints with the motion it uses. On the demo's world the reference run steps 0.53 m per frame and
// the query walk 1.36 m (median 1.08), so auto is no estimate of the query's motion there: the
// semantic mean error is printed for the default (1.0), auto and 1.5 beside the unfiltered one.
TEST_F(FilterCli, AutoMotionIsTheMapsMedianStep) {
  const Map opened = Map::open(map());
  const Sequence queries = read_sequence(query(), {.require_image_files = false});
  const auto run = [&](const std::vector<std::string>& extra, const std::string& out) {
    std::vector<std::string> args = {"localize", "--map", map(), "--sequence", query().string(), "--out",
                                     file(out).string(), "--mode", "semantic"};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto result = run_cli(args);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    const std::size_t at = result.err.find("localize: filter motion ");
    const std::string line = at == std::string::npos ? "" : result.err.substr(at, result.err.find('\n', at) - at);
    return std::pair(evaluate(opened, read_results_csv(file(out)), queries, out, {}).total.mean_error_m, line);
  };
  const auto [single, no_line] = run({}, "single.csv");
  EXPECT_EQ(no_line, "") << "no filter, no motion";
  const auto [by_default, default_line] = run({"--filter", "hmm"}, "default.csv");
  EXPECT_EQ(default_line, "localize: filter motion 1 m per frame (the default)");
  const auto [automatic, auto_line] = run({"--filter", "hmm", "--filter-motion", "auto"}, "auto.csv");
  const auto [given, given_line] = run({"--filter", "hmm", "--filter-motion", "1.5"}, "given.csv");
  EXPECT_EQ(given_line, "localize: filter motion 1.5 m per frame (--filter-motion)");
  std::printf("[filter] %s; semantic mean error %.3f m, --filter hmm: default %.3f m (%+.0f %%), auto %.3f m (%+.0f %%), "
              "1.5 m %.3f m (%+.0f %%)\n",
              auto_line.c_str(), single, by_default, 100 * (by_default / single - 1), automatic,
              100 * (automatic / single - 1), given, 100 * (given / single - 1));
  std::vector<double> steps;
  const std::vector<Frame> references = opened.frames();
  for (std::size_t i = 1; i < references.size(); ++i)
    steps.push_back(std::hypot(references[i].pose->t[0] - references[i - 1].pose->t[0],
                               references[i].pose->t[1] - references[i - 1].pose->t[1],
                               references[i].pose->t[2] - references[i - 1].pose->t[2]));
  std::ranges::sort(steps);
  EXPECT_EQ(auto_line, fmt::format("localize: filter motion {:.3g} m per frame (estimated from the map)", steps[steps.size() / 2]));
  EXPECT_NE(automatic, by_default);
  EXPECT_LE(given, 0.7 * single);  // the target, at the query walk's own motion scale
}

TEST_F(FilterCli, RefusesWhatItCannotFilter) {
  const auto fails = [&](std::vector<std::string> extra, const fs::path& sequence) {
    std::vector<std::string> args = {"localize", "--map", map(), "--sequence", sequence.string(), "--out",
                                     file("refused.csv").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto result = run_cli(args);
    EXPECT_NE(result.exit_code, 0);
    EXPECT_FALSE(fs::exists(file("refused.csv")));
    return result.err;
  };
  EXPECT_NE(fails({"--filter", "kalman"}, query()).find("--filter: 'kalman' is not a sequence filter"), std::string::npos);
  EXPECT_NE(fails({"--filter", "hmm", "--filter-motion", "0"}, query()).find("--filter-motion"), std::string::npos);
  EXPECT_NE(fails({"--filter", "hmm", "--filter-motion", "-1"}, query()).find("--filter-motion"), std::string::npos);
  const std::string motion = fails({"--filter", "hmm", "--filter-motion", "fast"}, query());
  EXPECT_NE(motion.find("--filter-motion expects a number or auto, got 'fast'"), std::string::npos) << motion;
  EXPECT_NE(fails({"--filter", "hmm-smooth", "--online"}, query()).find("--filter hmm is the online filter"),
            std::string::npos);
  const std::string temperature = fails({"--filter", "hmm", "--filter-temperature", "0"}, query());
  EXPECT_NE(temperature.find("--filter-temperature must be a positive number"), std::string::npos) << temperature;
  // A VPR-datasets query folder holds places, not a path in time.
  const fs::path vpr = file("vpr");
  fs::create_directories(vpr);
  test::write_bytes(vpr / "@0543256.96@4180019.62@10@S@037.75802@-122.51009@@@@@@@@@.jpg", "");
  const std::string err = fails({"--filter", "hmm"}, vpr);
  EXPECT_NE(err.find("--filter: "), std::string::npos) << err;
  EXPECT_NE(err.find("VPR-datasets folder has no frame order"), std::string::npos) << err;
}

// --filter-temperature replaces the mode's: a flatter likelihood changes the posteriors.
TEST_F(FilterCli, TemperatureSetsTheLikelihoodsSharpness) {
  const std::vector<ResultRow> sharp = localize(query(), "sharp.csv", {"--filter", "hmm", "--top-n", "1"}),
                               flat = localize(query(), "flat.csv",
                                               {"--filter", "hmm", "--top-n", "1", "--filter-temperature", "5"});
  ASSERT_EQ(sharp.size(), flat.size());
  double sharp_total = 0, flat_total = 0;
  for (std::size_t i = 0; i < sharp.size(); ++i) {
    sharp_total += sharp[i].score;
    flat_total += flat[i].score;
  }
  EXPECT_LT(flat_total, sharp_total / 2) << "a flatter likelihood spreads the posterior";
}

TEST_F(FilterCli, CompareAddsTheFilteredModes) {
  const auto result = run_cli({"eval", "--compare", "--map", map(), "--sequence", query().string(), "--out-dir",
                               file("compare").string(), "--filter", "hmm", "--filter", "hmm-smooth"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  for (const std::string mode : {"semantic", "local", "joint", "clip-global"})
    for (const std::string filter : {"", "+hmm", "+hmm-smooth"})
      EXPECT_NE(result.out.find("\n| " + mode + filter + " |"), std::string::npos) << mode + filter << "\n" << result.out;
  const auto bad = run_cli({"eval", "--map", map(), "--sequence", query().string(), "--results", file("x.csv").string(),
                            "--filter", "hmm"});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--filter and --filter-motion go with --compare"), std::string::npos) << bad.err;
}

// The API names its options in errors.
TEST_F(FilterCli, TrajectoryOptionsOutOfRangeAreNamed) {
  const Map opened = Map::open(map());
  const Localizer localizer(opened);
  EXPECT_NE(test::error_of([&] { Trajectory(localizer, {.filter = SequenceFilter::Hmm, .filter_motion_m = 0}); })
                .find("TrajectoryOptions::filter_motion_m must be a positive number"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { Trajectory(localizer, {.filter = SequenceFilter::Hmm, .filter_temperature = -1}); })
                .find("TrajectoryOptions::filter_temperature must be a positive number"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { parse_sequence_filter("hmm2"); }).find("'hmm2' is not a sequence filter"), std::string::npos);
  EXPECT_EQ(parse_sequence_filter(sequence_filter_name(SequenceFilter::HmmSmooth)), SequenceFilter::HmmSmooth);
  // Filtering unfiltered is every frame on its own, as without options.
  Trajectory plain(localizer), none(localizer, {.filter = SequenceFilter::None});
  const Sequence queries = read_sequence(query(), {.require_image_files = false});
  const std::vector<ImageInput> frames = image_inputs(std::span(queries.frames).first(10));
  const std::vector<Localization> a = plain.localize(frames), b = none.localize(frames);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].matches.at(0).reference, b[i].matches.at(0).reference);
}

TEST(TimeOrder, TumByTimestampOthersInTheirOrder) {
  const test::TempDir dir;
  test::write_bytes(dir / "rgb.txt", "3.0 c.png\n1.0 a.png\n2.0 b.png\n1.0 d.png\n");
  for (const char* name : {"a.png", "b.png", "c.png", "d.png"}) test::write_bytes(dir / name, "");
  const Sequence tum = read_sequence(dir.path(), {.require_image_files = false});
  EXPECT_EQ(time_order(tum), (std::vector<std::size_t>{1, 3, 2, 0}));  // equal timestamps in file order
  EXPECT_EQ(tum.frames[0].time_ns, 3'000'000'000);
  Sequence vpr = tum;
  vpr.layout = SequenceLayout::VprDatasets;
  EXPECT_NE(test::error_of([&] { time_order(vpr); }).find("has no frame order"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
