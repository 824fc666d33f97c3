// End-to-end tests of --precision and --allow-precision-mismatch: map build, localize, embed and
// bench clip on the tiny reference model; bf16 runs where the CPU has it and is refused elsewhere.
#include <gtest/gtest.h>

#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include "clip/linear.hpp"
#include "fmloc/clip.hpp"
#include "fmloc/core.hpp"
#include "io/safetensors.hpp"
#include "map/sqlite.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

std::string model_dir() { return (test::clip_testdata() / "tiny-a").string(); }
bool cpu_has_bf16() { return precision_unsupported_reason(Precision::Bf16).empty(); }

test::CommandResult build(const fs::path& dir, const std::string& map, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"map", "build", "--model", model_dir(), "--sequence", (dir / "ref").string(), "--out", map};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_cli(args);
}

test::CommandResult localize(const fs::path& dir, const std::string& map, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"localize", "--map", map, "--sequence", (dir / "query").string(), "--out",
                                   (dir / "results.csv").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_cli(args);
}

TEST(CliPrecision, RefusesAnUnknownPrecision) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const auto r = build(dir.path(), (dir / "map.sqlite").string(), {"--precision", "fp16"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--precision: 'fp16' is not a precision (fp32 or bf16)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "map.sqlite"));
}

TEST(CliPrecision, Bf16RunsOrSaysWhyNot) {
  test::TempDir dir;
  const auto embed = run_cli({"embed", "--model", model_dir(), "--precision", "bf16", "--text", "a photo of a cat",
                              "--out", (dir / "t.safetensors").string()});
  const auto bench = run_cli({"bench", "clip", "--json", "--threads", "1", "--runs", "1", "--precision", "bf16",
                              "--image-size", "32", "--patch-size", "16", "--vision-width", "32", "--vision-layers",
                              "1", "--vision-heads", "2", "--text-width", "32", "--text-layers", "1", "--text-heads",
                              "2", "--embed-dim", "16"});
  if (cpu_has_bf16()) {
    ASSERT_EQ(embed.exit_code, 0) << embed.err;
    EXPECT_NE(SafetensorsFile(dir / "t.safetensors").find("text.embeds"), nullptr);
    ASSERT_EQ(bench.exit_code, 0) << bench.err;
    EXPECT_EQ(nlohmann::json::parse(bench.out)["precision"], "bf16");
  } else {
    for (const auto* r : {&embed, &bench}) {
      EXPECT_EQ(r->exit_code, 1);
      EXPECT_NE(r->err.find("--precision: bf16 precision needs a CPU with avx512_bf16 or AMX; oneDNN runs this one with " +
                            kernel_isa()),
                std::string::npos)
          << r->err;
    }
    EXPECT_FALSE(fs::exists(dir / "t.safetensors"));
  }
}

TEST(CliPrecision, MapRecordsItsPrecisionAndQueriesMustMatchIt) {
  test::TempDir dir;
  test::write_photo_sequences(dir.path());
  const std::string map = (dir / "map.sqlite").string();
  ASSERT_EQ(build(dir.path(), map).exit_code, 0);
  auto info = run_cli({"map", "info", map});
  EXPECT_NE(info.out.find("precision      fp32\n"), std::string::npos) << info.out;
  if (cpu_has_bf16()) {
    const auto mismatch = localize(dir.path(), map, {"--precision", "bf16"});
    EXPECT_EQ(mismatch.exit_code, 1);
    EXPECT_NE(mismatch.err.find("was built at fp32 precision, and --precision asks for bf16"), std::string::npos)
        << mismatch.err;
    // A build at bf16 over the fp32 map is another map: refused without --rebuild.
    const auto over = build(dir.path(), map, {"--precision", "bf16"});
    EXPECT_EQ(over.exit_code, 1);
    EXPECT_NE(over.err.find("it was built with --precision fp32, this build asks for bf16"), std::string::npos) << over.err;
    ASSERT_EQ(build(dir.path(), map, {"--precision", "bf16", "--rebuild"}).exit_code, 0);
  } else {
    // The map a bf16 machine would have built: the same settings, recording bf16.
    sqlite::Database db(map, SQLITE_OPEN_READWRITE);
    db.exec("INSERT INTO settings (key, value) VALUES ('precision', 'bf16')");
  }
  info = run_cli({"map", "info", map});
  EXPECT_NE(info.out.find("precision      bf16\n"), std::string::npos) << info.out;
  const auto refused = localize(dir.path(), map);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("was built at bf16 precision, and --precision asks for fp32"), std::string::npos)
      << refused.err;
  EXPECT_NE(refused.err.find("--allow-precision-mismatch"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(dir / "results.csv"));
  const auto allowed = localize(dir.path(), map, {"--allow-precision-mismatch"});
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_TRUE(fs::exists(dir / "results.csv"));
  test::write_bytes(dir / "extra.txt", "a precision test label\n");
  const auto labels = run_cli({"map", "add-labels", map, (dir / "extra.txt").string()});
  EXPECT_EQ(labels.exit_code, 1);
  EXPECT_NE(labels.err.find("--allow-precision-mismatch"), std::string::npos) << labels.err;
  if (cpu_has_bf16()) {
    const auto matched = localize(dir.path(), map, {"--precision", "bf16"});
    EXPECT_EQ(matched.exit_code, 0) << matched.err;
  }
}

}  // namespace
}  // namespace fmloc
