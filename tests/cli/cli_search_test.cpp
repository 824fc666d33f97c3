// fmloc search: the table and --json (docs/formats.md) on the tiny CLIP model with real photos,
// checked against the model's own text and image embeddings.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>

#include "fmloc/clip.hpp"
#include "fmloc/fmloc.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

struct PhotoMap {
  test::TempDir dir;
  std::string map = (dir / "map.sqlite").string();
  std::string model = (test::clip_testdata() / "tiny-a").string();
  PhotoMap() {
    test::write_photo_sequences(dir.path());
    const auto built = run_cli({"map", "build", "--model", model, "--sequence", (dir / "ref").string(), "--out", map});
    EXPECT_EQ(built.exit_code, 0) << built.err;
  }
};

const PhotoMap& photo_map() {
  static const PhotoMap m;
  return m;
}

// The cosine of "a photo of a <text>" with each frame's image embedding, from the model itself.
std::vector<double> model_cosines(const std::string& text) {
  const Map map = Map::open(photo_map().map);
  ClipModel model = ClipModel::load(photo_map().model);
  const std::vector<std::string> prompt = {"a photo of a " + text};
  const Matrix t = model.encode_texts(prompt).embeds;
  double norm = 0;
  for (int d = 0; d < t.cols; ++d) norm += double(t.row(0)[d]) * t.row(0)[d];
  const Matrix images = map.embeddings();
  std::vector<double> out;
  for (int f = 0; f < images.rows; ++f) {
    double dot = 0;
    for (int d = 0; d < t.cols; ++d) dot += double(images.row(f)[d]) * t.row(0)[d];
    out.push_back(dot / std::sqrt(norm));
  }
  return out;
}

TEST(CliSearch, JsonRanksFramesByTheCosineOfThePromptFilledText) {
  const PhotoMap& m = photo_map();
  const auto result = run_cli({"search", "--map", m.map, "--json", "--top", "4", "a dog", "flowers"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const nlohmann::json out = nlohmann::json::parse(result.out);
  ASSERT_TRUE(out.is_array());
  ASSERT_EQ(out.size(), 2u);
  const std::vector<Frame> frames = Map::open(m.map).frames();
  for (const nlohmann::json& ranking : out) {
    EXPECT_EQ(ranking["by"], "frame");
    ASSERT_EQ(ranking["frames"].size(), 4u);
    std::vector<double> cosines = model_cosines(ranking["text"]);
    std::vector<double> sorted = cosines;
    std::ranges::sort(sorted, std::greater{});
    for (std::size_t i = 0; i < 4; ++i) {
      const nlohmann::json& f = ranking["frames"][i];
      EXPECT_NEAR(f["score"].get<double>(), sorted[i], 1e-5);
      const auto frame = std::ranges::find(frames, f["name"].get<std::string>(), &Frame::name);
      ASSERT_NE(frame, frames.end());
      EXPECT_NEAR(cosines[static_cast<std::size_t>(frame - frames.begin())], f["score"].get<double>(), 1e-5);
      EXPECT_TRUE(f["room"].is_string());
      EXPECT_EQ(f["pose"]["t"][0].get<double>(), frame->pose->t[0]);
      EXPECT_EQ(f["pose"]["q"].size(), 4u);
    }
  }
  EXPECT_EQ(out[0]["text"], "a dog");
  // The library's results, as the command prints them.
  const std::vector<std::string> texts = {"a dog", "flowers"};
  EXPECT_EQ(search_json(Localizer(Map::open(m.map)).search(texts, {.top = 4})), result.out);
}

TEST(CliSearch, RoomsHaveTheirBestFramesAndCentroid) {
  const PhotoMap& m = photo_map();
  const auto result = run_cli({"search", "--map", m.map, "--json", "--by", "room", "--room-frames", "2", "a dog"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const nlohmann::json rooms = nlohmann::json::parse(result.out).at(0).at("rooms");
  const auto all = run_cli({"search", "--map", m.map, "--json", "--top", "100", "a dog"});
  ASSERT_EQ(all.exit_code, 0) << all.err;
  const nlohmann::json frames = nlohmann::json::parse(all.out).at(0).at("frames");
  ASSERT_EQ(frames.size(), 5u);
  ASSERT_FALSE(rooms.empty());
  std::size_t counted = 0;
  for (const nlohmann::json& r : rooms) {
    // The room's frames, best first: its best two of the frame ranking, and its centroid theirs all.
    std::vector<nlohmann::json> own;
    std::array<double, 3> sum{};
    for (const nlohmann::json& f : frames)
      if (f["room"] == r["room"]) {
        own.push_back(f);
        for (std::size_t i = 0; i < 3; ++i) sum[i] += f["pose"]["t"][i].get<double>();
      }
    counted += own.size();
    ASSERT_EQ(r["frames"].size(), std::min<std::size_t>(2, own.size()));
    double total = 0;
    for (std::size_t i = 0; i < r["frames"].size(); ++i) {
      EXPECT_EQ(r["frames"][i], own[i]);
      total += own[i]["score"].get<double>();
    }
    EXPECT_NEAR(r["score"].get<double>(), total / static_cast<double>(r["frames"].size()), 1e-12);
    for (std::size_t i = 0; i < 3; ++i)
      EXPECT_NEAR(r["centroid"][i].get<double>(), sum[i] / static_cast<double>(own.size()), 1e-12);
  }
  EXPECT_EQ(counted, 5u);  // every frame in one of the rooms
  for (std::size_t i = 1; i < rooms.size(); ++i) EXPECT_GE(rooms[i - 1]["score"].get<double>(), rooms[i]["score"].get<double>());
}

TEST(CliSearch, TablePrintsOneRankingPerText) {
  const PhotoMap& m = photo_map();
  const auto result = run_cli({"search", "--map", m.map, "--top", "2", "a dog", "a cat"});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("a dog by frame\n    1  "), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("a cat by frame\n    1  "), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("\n    2  "), std::string::npos) << result.out;
  EXPECT_EQ(result.out.find("\n    3  "), std::string::npos) << result.out;
}

TEST(CliSearch, BadArgumentsAreOneClearError) {
  const PhotoMap& m = photo_map();
  const auto none = run_cli({"search", "--map", m.map});
  EXPECT_NE(none.exit_code, 0);
  EXPECT_NE(none.err.find("expected at least one TEXT"), std::string::npos) << none.err;
  const auto top = run_cli({"search", "--map", m.map, "--top", "0", "cup"});
  EXPECT_NE(top.exit_code, 0);
  EXPECT_NE(top.err.find("--top must be at least 1"), std::string::npos) << top.err;
  const auto by = run_cli({"search", "--map", m.map, "--by", "floor", "cup"});
  EXPECT_NE(by.exit_code, 0);
  EXPECT_NE(by.err.find("floor"), std::string::npos) << by.err;
  const auto prompt = run_cli({"search", "--map", m.map, "--prompt", "no placeholder", "cup"});
  EXPECT_NE(prompt.exit_code, 0);
  EXPECT_NE(prompt.err.find("--prompt"), std::string::npos) << prompt.err;
  // A text that is not UTF-8 is searched and printed as JSON all the same.
  const auto bytes = run_cli({"search", "--map", m.map, "--json", "caf\xe9"});
  ASSERT_EQ(bytes.exit_code, 0) << bytes.err;
  EXPECT_EQ(nlohmann::json::parse(bytes.out).at(0).at("text"), "caf\xef\xbf\xbd");
}

}  // namespace
}  // namespace fmloc
