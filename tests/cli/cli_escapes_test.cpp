// Text from files reaches the terminal escaped (fmloc::printable): a room or label with a terminal
// escape sequence and a line break, printed by map info, eval, landmarks learn and an error.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "fmloc/sequence.hpp"
#include "sim/synthetic.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

constexpr const char* kHostile = "red\x1b[31mroom\nforged line";
constexpr const char* kEscaped = "red\\x1b[31mroom\\x0aforged line";

// No ESC, no C1 CSI and no line that the hostile text forged.
void expect_clean(const std::string& text, const std::string& what) {
  EXPECT_EQ(text.find('\x1b'), std::string::npos) << what << ": " << text;
  EXPECT_EQ(text.find("\xc2\x9b"), std::string::npos) << what;
  EXPECT_EQ(text.find("\nforged line"), std::string::npos) << what << ": " << text;
}

// The synthetic world's sequences with one room renamed to kHostile in both.
void write_sequences(const fs::path& dir) {
  write_synthetic_sequences(synthetic_world(kSyntheticModel), dir);
  for (const char* run : {"reference", "query"}) {
    Sequence s = read_sequence(dir / run, {.require_image_files = false});
    const std::string room = *s.frames.front().room;
    for (Frame& f : s.frames)
      if (f.room == room) f.room = kHostile;
    write_poses_csv(dir / run / "poses.csv", s.frames);
  }
}

TEST(TerminalEscapes, PrintableEscapesControlsAndKeepsText) {
  EXPECT_EQ(printable(kHostile), kEscaped);
  EXPECT_EQ(printable("\x07\x7f\xc2\x9b" "2J"), "\\x07\\x7f\\x9b2J");
  for (const char* plain : {"kitchen", "office (2nd floor), a/b_c-d.png", "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80", "a\\x1b"})
    EXPECT_EQ(printable(plain), plain);
  EXPECT_EQ(printable(printable(kHostile)), printable(kHostile));
}

TEST(TerminalEscapes, RoomsLabelsAndErrorsFromFilesAreEscaped) {
  test::TempDir dir;
  write_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  const auto built = run_cli({"map", "build", "--model", kSyntheticModel, "--sequence", (dir / "reference").string(),
                              "--out", map});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  // A label with the escape and a line break (a label file's escaped form).
  test::write_bytes(dir / "labels.txt",
                    std::string(
                        "# labels escaped: \\\\ is a backslash, \\xHH the byte HH, \\e alone an empty label\n") +
                        "red\\x1b[31mroom\\x0aforged line\n");
  const auto added = run_cli({"map", "add-labels", map, (dir / "labels.txt").string()});
  ASSERT_EQ(added.exit_code, 0) << added.err;
  expect_clean(added.out + added.err, "map add-labels");

  const auto info = run_cli({"map", "info", map});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find(kEscaped), std::string::npos) << info.out;
  expect_clean(info.out, "map info");

  const auto localized = run_cli({"localize", "--map", map, "--sequence", (dir / "query").string(), "--out",
                                  (dir / "results.csv").string()});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  const auto eval = run_cli({"eval", "--map", map, "--results", (dir / "results.csv").string(), "--sequence",
                             (dir / "query").string()});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_NE(eval.out.find(fmt::format("| {} |", "red\\x1b[31mroom forged line")), std::string::npos) << eval.out;
  expect_clean(eval.out, "eval");

  const auto learned = run_cli({"landmarks", "learn", "--map", map, "--sequence", (dir / "query").string(), "--out",
                                (dir / "landmarks.txt").string(), "--min-gain", "0"});
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  EXPECT_NE(learned.out.find(fmt::format("| {} |", kEscaped)), std::string::npos) << learned.out;
  expect_clean(learned.out, "landmarks learn");

  // An error naming an image of a pairs file: one line, escaped.
  test::write_bytes(dir / "pairs.csv", std::string("reference,query,tx,ty,tz,qx,qy,qz,qw\n\"") + kHostile +
                                           "\",x.png,0,0,0,0,0,0,1\nq,r,0,0,0,0,0,0,1\n");
  const auto align = run_cli({"align", "--reference", (dir / "reference").string(), "--query",
                              (dir / "query").string(), "--pairs", (dir / "pairs.csv").string(), "--out",
                              (dir / "aligned").string()});
  EXPECT_EQ(align.exit_code, 1) << align.err;
  EXPECT_NE(align.err.find("red\\x1b[31mroom"), std::string::npos) << align.err;
  EXPECT_EQ(std::ranges::count(align.err, '\n'), 1) << align.err;
  expect_clean(align.err, "align");
}

}  // namespace
}  // namespace fmloc
