// End-to-end tests of fmloc map, localize, eval and landmarks: the real executable on the tiny
// reference CLIP model with real photographs, and on the synthetic world.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "fmloc/sequence.hpp"
#include "io/sha256.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

std::string model_dir() { return (test::clip_testdata() / "tiny-a").string(); }

test::CommandResult build(const fs::path& dir, const std::string& map, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"map", "build", "--model", model_dir(), "--sequence", (dir / "ref").string(),
                                   "--out", map};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_cli(args);
}

std::string export_of(const std::string& map, const fs::path& csv) {
  const auto result = run_cli({"map", "export", map, "--out", csv.string()});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return read_file(csv);
}

std::string localize(const fs::path& dir, const std::string& map, const fs::path& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"localize", "--map", map, "--sequence", (dir / "query").string(), "--out", out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto result = run_cli(args);
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return read_file(out);
}

int count_lines(const std::string& text) { return static_cast<int>(std::ranges::count(text, '\n')); }

TEST(CliPipeline, BuildLocalizeEvaluateOnTheTinyModel) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  const auto built = build(dir.path(), map);
  ASSERT_EQ(built.exit_code, 0) << built.err;
  EXPECT_NE(built.err.find("5/5 images (100%)"), std::string::npos) << built.err;

  const auto info = run_cli({"map", "info", map});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("5 (5 described, 5 with poses)"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("clip sha256:"), std::string::npos);
  EXPECT_NE(info.out.find("kitchen 3, office 2"), std::string::npos) << info.out;

  const std::string exported = export_of(map, dir / "export.csv");
  EXPECT_EQ(count_lines(exported), 6);
  EXPECT_TRUE(exported.starts_with("image,sha256,tx,ty,tz,qx,qy,qz,qw,true_room,room,room_candidates,objects,"));
  EXPECT_LT(exported.find("pillow_dogs"), exported.find("pillow_flower"));  // sorted by name

  const std::string results = localize(dir.path(), map, dir / "results.csv");
  EXPECT_TRUE(results.starts_with("query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw\n"));
  EXPECT_EQ(count_lines(results), 1 + 3 * 5);  // three queries, top 5 each
  const std::string top2 = localize(dir.path(), map, dir / "top2.csv", {"--top-n", "2"});
  EXPECT_EQ(count_lines(top2), 1 + 3 * 2);
  const std::string unknown = localize(dir.path(), map, dir / "unknown.csv", {"--min-score", "1000"});
  EXPECT_EQ(count_lines(unknown), 1 + 3);
  EXPECT_NE(unknown.find(",1,unknown,,,,"), std::string::npos) << unknown;

  const auto eval = run_cli({"eval", "--map", map, "--results", (dir / "results.csv").string(), "--sequence",
                             (dir / "query").string(), "--out-dir", (dir / "eval").string()});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_NE(eval.out.find("| total | 3 | 3 |"), std::string::npos) << eval.out;
  EXPECT_TRUE(fs::exists(dir / "eval" / "eval.csv"));
  EXPECT_TRUE(fs::exists(dir / "eval" / "eval.json"));
  const auto refused = run_cli({"eval", "--map", map, "--results", (dir / "unknown.csv").string(), "--sequence",
                                (dir / "query").string()});
  ASSERT_EQ(refused.exit_code, 0) << refused.err;
  EXPECT_NE(refused.out.find("| total | 3 | 0 |"), std::string::npos) << refused.out;
  EXPECT_NE(eval.err.find(": read as fmloc (--results-format auto)"), std::string::npos) << eval.err;

  // hloc's poses of the queries, written as utils/io.py write_poses writes them (name qw qx qy qz
  // tx ty tz, camera-from-world) from the ground truth itself: every error 0.
  std::string hloc;
  for (const Frame& f : read_sequence(dir / "query").frames) {
    const auto [x, y, z, w] = f.pose->q;
    // Camera-from-world: R^T (the conjugate) and -R^T t.
    const std::array<double, 4> q{-x, -y, -z, w};
    const auto& t = f.pose->t;
    // R^T t = t + 2 q_v x (q_v x t + w t) with q_v = (-x, -y, -z).
    const std::array<double, 3> v{q[0], q[1], q[2]};
    const auto cross = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
      return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    };
    const std::array<double, 3> c = cross(v, t);
    const std::array<double, 3> inner{c[0] + w * t[0], c[1] + w * t[1], c[2] + w * t[2]};
    const std::array<double, 3> outer = cross(v, inner);
    hloc += fmt::format("{} {} {} {} {} {} {} {}\n", f.name, w, q[0], q[1], q[2], -(t[0] + 2 * outer[0]),
                        -(t[1] + 2 * outer[1]), -(t[2] + 2 * outer[2]));
  }
  test::write_bytes(dir / "hloc_poses.txt", hloc);
  const auto poses = run_cli({"eval", "--map", map, "--results", (dir / "hloc_poses.txt").string(), "--sequence",
                              (dir / "query").string(), "--out-dir", (dir / "hloc").string()});
  ASSERT_EQ(poses.exit_code, 0) << poses.err;
  EXPECT_NE(poses.err.find("read as hloc-poses (--results-format auto)"), std::string::npos) << poses.err;
  EXPECT_NE(poses.err.find("hloc's poses are camera-from-world (R, t); evaluated as camera-to-world (R^T, -R^T t)"),
            std::string::npos)
      << poses.err;
  EXPECT_NE(poses.out.find("#### Error to the matched reference (the paper's)"), std::string::npos) << poses.out;
  EXPECT_NE(poses.out.find("| total | 3 | 3 | 0.00 | 0.00 | 0.00 | 0.00 | 100.0 | 100.0 | 100.0 |"), std::string::npos)
      << poses.out;
  EXPECT_NE(read_file(dir / "hloc" / "eval.json").find("\"pose_recall_pct\""), std::string::npos);

  // A second build of the same sequence encodes nothing and changes nothing.
  const auto again = build(dir.path(), map);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("0 encoded now, 5 already described"), std::string::npos) << again.err;
  EXPECT_EQ(export_of(map, dir / "export2.csv"), exported);
}

TEST(CliPipeline, AddLabelsEncodesOnlyTheNewLabels) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  ASSERT_EQ(build(dir.path(), map).exit_code, 0);
  const std::string before = export_of(map, dir / "before.csv");
  test::write_bytes(dir / "new.txt", "# more\nwooden spoon\nflower vase\n");
  const auto added = run_cli({"map", "add-labels", map, (dir / "new.txt").string()});
  ASSERT_EQ(added.exit_code, 0) << added.err;
  EXPECT_NE(added.err.find("2 labels added (114 in all), 5 frames rescored"), std::string::npos) << added.err;
  const auto info = run_cli({"map", "info", map});
  EXPECT_NE(info.out.find("object labels  114"), std::string::npos) << info.out;
  // The image embeddings stay, the cosines grow.
  const std::string after = export_of(map, dir / "after.csv");
  EXPECT_NE(after, before);
  // Adding a label the map has fails and leaves the map as it was.
  const std::string bytes = sha256_file_hex(map);
  const auto again = run_cli({"map", "add-labels", map, (dir / "new.txt").string()});
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.err.find("wooden spoon"), std::string::npos) << again.err;
  EXPECT_EQ(sha256_file_hex(map), bytes);
  // The build's own command still resumes the grown map (its labels begin the map's list).
  const auto rebuilt = build(dir.path(), map);
  EXPECT_EQ(rebuilt.exit_code, 0) << rebuilt.err;
  EXPECT_EQ(export_of(map, dir / "after2.csv"), after);
}

TEST(CliPipeline, RefusesAnotherModelWithoutRebuild) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  ASSERT_EQ(build(dir.path(), map).exit_code, 0);
  const std::string bytes = sha256_file_hex(map);
  const auto other = run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-b").string(), "--sequence",
                              (dir / "ref").string(), "--out", map});
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_NE(other.err.find("another model"), std::string::npos) << other.err;
  EXPECT_NE(other.err.find("--rebuild"), std::string::npos) << other.err;
  EXPECT_EQ(sha256_file_hex(map), bytes);
  const auto prompt = build(dir.path(), map, {"--prompt", "a picture of a {}"});
  EXPECT_NE(prompt.err.find("--prompt"), std::string::npos) << prompt.err;
  const auto rebuilt = run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-b").string(), "--sequence",
                                (dir / "ref").string(), "--out", map, "--rebuild"});
  EXPECT_EQ(rebuilt.exit_code, 0) << rebuilt.err;
  // localize takes the model recorded in the map, and refuses a --model that is another one.
  localize(dir.path(), map, dir / "r.csv");
  const auto wrong = run_cli({"localize", "--map", map, "--sequence", (dir / "query").string(), "--out",
                              (dir / "r2.csv").string(), "--model", model_dir()});
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.err.find("is not the one the map"), std::string::npos) << wrong.err;
}

TEST(CliPipeline, BadInputFailsClearlyAndLeavesTheMap) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  ASSERT_EQ(build(dir.path(), map).exit_code, 0);
  const std::string bytes = sha256_file_hex(map);
  const auto expect_failure = [&](const test::CommandResult& r, const std::string& message) {
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_EQ(sha256_file_hex(map), bytes);
  };
  test::write_bytes(dir / "dup.txt", "chair\ntable\nchair\n");
  expect_failure(build(dir.path(), map, {"--labels", (dir / "dup.txt").string()}), "dup.txt:3");
  test::write_bytes(dir / "empty.txt", "# nothing\n\n");
  expect_failure(build(dir.path(), map, {"--labels", (dir / "empty.txt").string()}), "empty.txt");
  expect_failure(build(dir.path(), map, {"--top-k", "3"}), "{l4}");
  expect_failure(build(dir.path(), map, {"--prompt", "no placeholder"}), "no placeholder");
  expect_failure(run_cli({"localize", "--map", (dir / "missing.sqlite").string(), "--sequence",
                          (dir / "query").string(), "--out", (dir / "r.csv").string()}),
                 "missing.sqlite");
  test::write_bytes(dir / "landmarks.txt", "no such label\n");
  expect_failure(run_cli({"localize", "--map", map, "--sequence", (dir / "query").string(), "--out",
                          (dir / "r.csv").string(), "--landmarks", (dir / "landmarks.txt").string()}),
                 "no such label");
  test::write_bytes(dir / "results.csv", "query,rank,match,score\nx,1,y,2\n");
  expect_failure(run_cli({"eval", "--map", map, "--results", (dir / "results.csv").string(), "--sequence",
                          (dir / "query").string()}),
                 "not a results file");
  test::write_bytes(dir / "results.csv", "query,reference\nx,y\n");  // a predictions file of other queries
  expect_failure(run_cli({"eval", "--map", map, "--results", (dir / "results.csv").string(), "--sequence",
                          (dir / "query").string()}),
                 "query \"x\" is not in the query sequence");
  test::write_bytes(dir / "text.sqlite", "hello");
  expect_failure(run_cli({"map", "info", (dir / "text.sqlite").string()}), "text.sqlite");

  // A corrupt image fails the build naming it; the frames described before stay, and once the
  // image is fixed the same command finishes the map.
  test::write_bytes(dir / "ref" / "vpr_q1.jpg", "not a jpeg");
  const auto corrupt = build(dir.path(), map);
  EXPECT_EQ(corrupt.exit_code, 1);
  EXPECT_NE(corrupt.err.find("vpr_q1.jpg"), std::string::npos) << corrupt.err;
  EXPECT_EQ(run_cli({"map", "info", map}).exit_code, 0);
  test::copy_file(test::clip_testdata() / "images" / "vpr_q1.jpg", dir / "ref" / "vpr_q1.jpg");
  const auto fixed = build(dir.path(), map);
  EXPECT_NE(fixed.err.find("1 encoded now, 4 already described"), std::string::npos) << fixed.err;
}

// Killing map build at any moment and running it again gives the map an uninterrupted build gives.
TEST(CliPipeline, SigkilledBuildResumesToTheSameMap) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path(), 8);  // 40 frames
  const std::vector<std::string> common = {"--batch-size", "2", "--threads", "1"};
  const std::string whole = (dir / "whole.sqlite").string();
  ASSERT_EQ(build(dir.path(), whole, common).exit_code, 0);
  const std::string expected_export = export_of(whole, dir / "whole.csv");
  const std::string expected_results = localize(dir.path(), whole, dir / "whole_results.csv");

  // Kill points: while the model loads, and once the build has stored 2, 10 and 30 of 40 frames
  // (read from its progress lines, one per batch), which lands the kill somewhere in the next batch.
  ::setenv("FMLOC_PROGRESS_INTERVAL", "0", 1);
  for (const int after_frames : {0, 2, 10, 30}) {
    const std::string map = (dir / ("killed" + std::to_string(after_frames) + ".sqlite")).string();
    const fs::path progress = dir / "progress.txt";
    std::vector<std::string> args = {"map", "build", "--model", model_dir(), "--sequence", (dir / "ref").string(),
                                     "--out", map};
    args.insert(args.end(), common.begin(), common.end());
    const int pid = test::start_cli(args, progress);
    const std::string wanted = "map build: " + std::to_string(after_frames) + "/40";
    for (int waited_ms = 0; after_frames > 0 && waited_ms < 60'000; waited_ms += 5) {
      if (fs::exists(progress) && read_file(progress).find(wanted) != std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    const auto resumed = build(dir.path(), map, common);
    ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
    if (after_frames > 0) {
      EXPECT_EQ(resumed.err.find(" 0 already described"), std::string::npos) << after_frames << ": " << resumed.err;
    }
    EXPECT_EQ(export_of(map, dir / "killed.csv"), expected_export) << after_frames;
    EXPECT_EQ(localize(dir.path(), map, dir / "killed_results.csv"), expected_results) << after_frames;
  }
  ::unsetenv("FMLOC_PROGRESS_INTERVAL");
}

TEST(CliPipeline, LandmarksLearnWritesTheList) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  ASSERT_EQ(build(dir.path(), map).exit_code, 0);
  const auto learned = run_cli({"landmarks", "learn", "--map", map, "--sequence", (dir / "query").string(), "--test",
                                (dir / "query").string(), "--out", (dir / "landmarks.txt").string(), "--min-gain", "0"});
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  EXPECT_NE(learned.out.find("Room labels stay those of the full label list"), std::string::npos);
  EXPECT_NE(learned.out.find("| label | mean error without it [m] | change [m] | landmark |"), std::string::npos);
  EXPECT_EQ(count_lines(learned.out), 3 + 2 + 112 + 2 + 1 + 1) << learned.out;
  EXPECT_NE(learned.out.find("Test on"), std::string::npos);
  // Every label with a change >= 0 is a landmark at --min-gain 0, and localize takes the list.
  EXPECT_TRUE(read_file(dir / "landmarks.txt").starts_with("# fmloc landmarks learn"));
  EXPECT_NE(read_file(dir / "landmarks.txt").find("\n# landmark-rule: intersect\n"), std::string::npos);
  localize(dir.path(), map, dir / "r.csv", {"--landmarks", (dir / "landmarks.txt").string()});
}

TEST(CliPipeline, LandmarkRulesGreedySearchHoldoutAndFromMap) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string(), landmarks = (dir / "landmarks.txt").string();
  ASSERT_EQ(build(dir.path(), map).exit_code, 0);
  const auto learn = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"landmarks", "learn", "--map", map, "--out", landmarks};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_cli(args);
  };
  const auto failure = [&](const test::CommandResult& r, const std::string& message) {
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
  };
  const std::string query = (dir / "query").string();
  const auto greedy = learn({"--sequence", query, "--search", "greedy", "--min-gain", "0", "--holdout", "0.34",
                             "--landmark-rule", "restrict", "--landmark-empty", "room"});
  ASSERT_EQ(greedy.exit_code, 0) << greedy.err;
  EXPECT_NE(greedy.out.find("Greedy backward elimination on"), std::string::npos) << greedy.out;
  EXPECT_NE(greedy.out.find("(2 learning queries, 5 references, 112 labels; rule restrict, empty descriptors: room)"),
            std::string::npos) << greedy.out;
  EXPECT_NE(greedy.out.find("| step | removed | mean error [m] |"), std::string::npos);
  EXPECT_NE(greedy.out.find("On the held-out queries (1 queries): mean error"), std::string::npos) << greedy.out;
  const std::string file = read_file(landmarks);
  EXPECT_NE(file.find("\n# landmark-rule: restrict\n"), std::string::npos) << file;

  // localize takes the file's rule, and a different --landmark-rule is an error.
  const auto restricted = run_cli({"localize", "--map", map, "--sequence", query, "--out", (dir / "r.csv").string(),
                                   "--landmarks", landmarks, "--landmark-empty", "unknown"});
  ASSERT_EQ(restricted.exit_code, 0) << restricted.err;
  EXPECT_NE(restricted.err.find("landmarks (restrict) left 0 queries without an object (unknown)"), std::string::npos)
      << restricted.err;
  failure(run_cli({"localize", "--map", map, "--sequence", query, "--out", (dir / "r.csv").string(), "--landmarks",
                   landmarks, "--landmark-rule", "intersect"}),
          "--landmark-rule intersect differs from the rule " + landmarks + " was learned with (restrict)");
  // A file without the rule line (an earlier fmloc's) means intersect.
  std::string first_landmark;
  std::istringstream lines(file);
  while (std::getline(lines, first_landmark) && first_landmark.starts_with('#')) {
  }
  ASSERT_FALSE(first_landmark.empty()) << file;
  test::write_bytes(dir / "old.txt", "# an earlier fmloc\n" + first_landmark + "\n");
  const auto old = run_cli({"localize", "--map", map, "--sequence", query, "--out", (dir / "r.csv").string(),
                            "--landmarks", (dir / "old.txt").string()});
  ASSERT_EQ(old.exit_code, 0) << old.err;
  EXPECT_NE(old.err.find("1 landmarks (intersect) left "), std::string::npos) << old.err;
  // eval counts the queries the landmarks left empty as localize did (their objects column is empty).
  const std::size_t at = old.err.find("1 landmarks (intersect) left ") + 29;
  const int emptied = std::stoi(old.err.substr(at));
  const auto evaluated = run_cli({"eval", "--map", map, "--results", (dir / "r.csv").string(), "--sequence", query});
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.err;
  EXPECT_EQ(evaluated.out.find("had no object left by the landmarks") != std::string::npos, emptied > 0) << evaluated.out;
  if (emptied > 0) {
    EXPECT_NE(evaluated.out.find(std::to_string(emptied) + " of 3 queries had no object"), std::string::npos);
  }
  failure(run_cli({"localize", "--map", map, "--sequence", query, "--out", (dir / "r.csv").string(), "--landmarks",
                   (dir / "old.txt").string(), "--landmark-rule", "restrict"}),
          "differs from the rule");
  test::write_bytes(dir / "bad.txt", "# landmark-rule: refill\n" + first_landmark + "\n");
  failure(run_cli({"localize", "--map", map, "--sequence", query, "--out", (dir / "r.csv").string(), "--landmarks",
                   (dir / "bad.txt").string()}),
          "bad.txt:1: 'refill' is not a landmark rule");
  failure(run_cli({"localize", "--map", map, "--sequence", query, "--out", (dir / "r.csv").string(),
                   "--landmark-empty", "bogus"}),
          "--landmark-empty: 'bogus' is not a choice for empty descriptors");

  // From the map alone: each reference a query against those farther than the radius.
  const auto from_map = learn({"--from-map", "--exclude-radius", "1.5"});
  ASSERT_EQ(from_map.exit_code, 0) << from_map.err;
  EXPECT_NE(from_map.out.find("on the map's references (excluding 1.5 m around each) (5 learning queries"),
            std::string::npos) << from_map.out;
  // References 1 m apart: with the default 2 m the middle one has no reference farther away.
  failure(learn({"--from-map"}), "--exclude-radius: map frame \"pillow_dogs_progressive.jpg\" has no other reference "
                                 "farther than 2 m from it");
  failure(learn({"--from-map", "--sequence", query}), "either --sequence DIR");
  failure(learn({"--sequence", query, "--holdout", "1"}), "--holdout must be at least 0 and below 1");
  failure(learn({"--sequence", query, "--search", "best"}), "--search: 'best' is not a landmark search");
}

TEST(CliPipeline, DemoRunsEveryStageOnTheSyntheticWorld) {
  test::TempDir dir;
  const auto demo = run_cli({"demo", "--out-dir", dir.path().string()});
  ASSERT_EQ(demo.exit_code, 0) << demo.err;
  // A summary that fits one screen: every mode's total alone and filtered, the random match, the
  // filter's effect and the landmark verdict; the commands' full tables go to tables.md.
  EXPECT_LE(std::count(demo.out.begin(), demo.out.end(), '\n'), 45) << demo.out;
  EXPECT_NE(demo.out.find("SYNTHETIC"), std::string::npos);
  EXPECT_NE(demo.out.find("| semantic (FM-Loc) | "), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("| clip-global | "), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("| random match |"), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("lowers FM-Loc's mean error by"), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("The default pipeline (intersect, leave-one-out)"), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find((dir / "tables.md").string()), std::string::npos) << demo.out;
  std::ifstream tables_file(dir / "tables.md");
  const std::string tables((std::istreambuf_iterator<char>(tables_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(tables.find("| FM-Loc, all labels |"), std::string::npos) << tables;
  EXPECT_NE(tables.find("| semantic+hmm |"), std::string::npos) << tables;
  EXPECT_NE(tables.find("| joint+hmm-smooth |"), std::string::npos) << tables;
  EXPECT_TRUE(fs::exists(dir / "report" / "index.html"));
  // stderr is no terminal here: a step that takes well under 10 s shows only its final line (the
  // comparisons, without and with the filter, run twice).
  for (const auto& [step, count] : {std::pair<std::string, int>{"map build: ", 1}, {"eval verify: ", 2}, {"eval: ", 2}}) {
    int lines = 0;
    std::istringstream err(demo.err);
    for (std::string line; std::getline(err, line);) lines += line.starts_with(step) && line.find(" images (") != std::string::npos;
    EXPECT_EQ(lines, count) << step << "\n" << demo.err;
  }
  for (const char* file : {"map.sqlite", "results.csv", "eval.csv", "eval.json", "landmarks.txt", "reference/poses.csv"})
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  // The commands work on the synthetic world's files like on any others.
  const auto info = run_cli({"map", "info", (dir / "map.sqlite").string()});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("200 (200 described, 200 with poses)"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("synthetic:office-floor"), std::string::npos);
}

}  // namespace
}  // namespace fmloc
