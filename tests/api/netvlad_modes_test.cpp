// NetVLAD and Patch-NetVLAD inside fmloc's workflow: maps that store their descriptors (map build
// --netvlad) and the netvlad and patchnetvlad modes, on the Patch-NetVLAD test photos with the
// random-weight checkpoint (testdata/patchnetvlad).
#include <gtest/gtest.h>

#include <fstream>

#include "fmloc/evaluation.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "map/map_store.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

fs::path data_dir() { return test::testdata("patchnetvlad"); }
fs::path checkpoint() { return data_dir() / "models" / "pnv_random_k16_WPCA128.pth.tar"; }
std::string config_file() { return (data_dir() / "configs" / "speed.ini").string(); }

std::vector<fs::path> image_list(const std::string& list) {
  std::ifstream in(data_dir() / list);
  std::vector<fs::path> images;
  for (std::string line; std::getline(in, line);) images.push_back(data_dir() / line);
  return images;
}

// A sequence folder of the listed images, in the list's order, the i-th at x = i.
void write_posed_folder(const fs::path& dir, const std::string& list) {
  fs::create_directories(dir);
  std::string poses = "image,tx,ty,tz,qx,qy,qz,qw\n";
  int x = 0;
  for (const fs::path& image : image_list(list)) {
    test::copy_file(image, dir / image.filename());
    poses += image.filename().string() + "," + std::to_string(x++) + ",0,0,0,0,0,1\n";
  }
  test::write_bytes(dir / "poses.csv", poses);
}

class NetVladModes : public testing::Test {
 protected:
  // The index images in index_images.txt's order, so that map order is the index rows'.
  void SetUp() override { write_posed_folder(dir_ / "ref", "index_images.txt"); }
  MapBuildOptions options(bool netvlad) const {
    MapBuildOptions o{.model = (test::clip_testdata() / "tiny-a").string()};
    if (netvlad) o.netvlad = checkpoint().string(), o.patchnetvlad_config = config_file();
    return o;
  }
  std::vector<std::string> ranked(const Localizer& localizer, const fs::path& query) const {
    std::vector<std::string> names;
    for (const ReferenceMatch& m : localizer.localize(query).matches) names.push_back(m.reference);
    return names;
  }
  // What fmloc patchnetvlad extract and match give on the test photos (tested against the official code).
  std::vector<PatchNetVladQueryMatch> official_matches() const {
    const PatchNetVladConfig config = patchnetvlad_config(config_file());
    const PatchNetVladExtractor extractor(checkpoint(), config);
    const std::vector<fs::path> index = image_list("index_images.txt"), queries = image_list("query_images.txt");
    write_patchnetvlad_features(extractor, index, dir_ / "index");
    write_patchnetvlad_features(extractor, queries, dir_ / "query");
    return match_patchnetvlad(config, queries, index, dir_ / "query", dir_ / "index");
  }
  // The query images with poses: each at its reference's place.
  fs::path query_folder() const {
    write_posed_folder(dir_ / "query", "query_images.txt");
    return dir_ / "query";
  }
  fs::path map() const { return dir_ / "map.fmloc"; }
  test::TempDir dir_;
};

TEST_F(NetVladModes, ABuildWithoutTheFlagAddsNothingAndTheSameBuildWithItAddsTheDescriptors) {
  build_map(dir_ / "ref", map(), options(false));
  EXPECT_TRUE(map_info(map()).netvlad_identity.empty());
  EXPECT_EQ(test::query_text(map(), "PRAGMA user_version"), "2");  // an fmloc of version 2 still reads it
  EXPECT_NE(test::error_of([&] { Localizer(Map::open(map()), {.mode = MatchMode::NetVlad}); })
                .find("the map has no NetVLAD descriptors"),
            std::string::npos);

  const MapBuildSummary added = build_map(dir_ / "ref", map(), options(true));
  EXPECT_EQ(added.encoded, 0);
  EXPECT_EQ(added.netvlad_described, 4);
  EXPECT_EQ(build_map(dir_ / "ref", map(), options(true)).netvlad_described, 0);  // nothing left to add
  const MapInfo info = map_info(map());
  EXPECT_EQ(info.with_netvlad, 4);
  EXPECT_EQ(info.patchnetvlad_config, config_file());
  EXPECT_EQ(info.netvlad_identity.rfind("patchnetvlad sha256:", 0), 0u);
  // 400x300 gives a 25 x 18 conv5_3 grid, 21 x 14 patches of size 5: a header of 2 int32, 128 x 294 floats.
  EXPECT_EQ(info.patch_descriptor_bytes, 4 * (2 + 128 * 294) * 4);
  EXPECT_EQ(test::query_text(map(), "PRAGMA user_version"), "3");
}

TEST_F(NetVladModes, TheNetVladStepReportsProgressStopsWhenAskedAndResumes) {
  MapBuildOptions o = options(true);
  std::vector<int> done;
  o.on_progress = [&](const Progress& p) {
    if (p.step != Progress::Step::NetVlad) return true;
    EXPECT_EQ(p.total, 4);
    done.push_back(p.done);
    return p.done < 2;  // stop after the second frame's descriptors
  };
  EXPECT_THROW(build_map(dir_ / "ref", map(), o), Cancelled);
  EXPECT_EQ(done, (std::vector<int>{1, 2}));
  EXPECT_EQ(map_info(map()).with_netvlad, 2);
  o.on_progress = {};
  EXPECT_EQ(build_map(dir_ / "ref", map(), o).netvlad_described, 2);  // the other two
  EXPECT_EQ(map_info(map()).with_netvlad, 4);
}

TEST_F(NetVladModes, RanksEachQueryAsPatchNetVladMatchDoes) {
  build_map(dir_ / "ref", map(), options(true));
  const std::vector<fs::path> index = image_list("index_images.txt"), queries = image_list("query_images.txt");
  const std::vector<PatchNetVladQueryMatch> expected = official_matches();

  const Map opened = Map::open(map());
  const Localizer patch(opened, {.top_n = 10, .mode = MatchMode::PatchNetVlad});
  const Localizer global(opened, {.top_n = 10, .mode = MatchMode::NetVlad});
  const Localizer two(opened, {.top_n = 10, .mode = MatchMode::PatchNetVlad, .patchnetvlad_candidates = 2});
  auto names = [&](const std::vector<int>& rows) {
    std::vector<std::string> out;
    for (const int row : rows) out.push_back(index[row].filename().string());
    return out;
  };
  for (std::size_t q = 0; q < queries.size(); ++q) {
    SCOPED_TRACE(queries[q].string());
    const Localization where = patch.localize(queries[q]);
    std::vector<std::string> reranked;
    for (const ReferenceMatch& m : where.matches) reranked.push_back(m.reference);
    EXPECT_EQ(reranked, names(expected[q].reranked));
    EXPECT_EQ(ranked(global, queries[q]), names(expected[q].netvlad));
    for (std::size_t k = 0; k < where.matches.size(); ++k) {
      const auto position = std::ranges::find(expected[q].netvlad, expected[q].reranked[k]) - expected[q].netvlad.begin();
      EXPECT_EQ(where.matches[k].score, -expected[q].scores[position].normalized);
    }
    EXPECT_EQ(global.localize(queries[q]).matches[0].score, 1.0 - 0.5 * expected[q].netvlad_l2sq[0]);
    // Two candidates: NetVLAD's first two, reranked among themselves.
    std::vector<std::string> first_two = names({expected[q].netvlad[0], expected[q].netvlad[1]});
    std::vector<std::string> got = ranked(two, queries[q]);
    EXPECT_EQ(got.size(), 2u);
    std::ranges::sort(got);
    std::ranges::sort(first_two);
    EXPECT_EQ(got, first_two);
  }
}

TEST_F(NetVladModes, AMovedCheckpointIsFoundByItsHash) {
  test::copy_file(checkpoint(), dir_ / "model.pth.tar");
  MapBuildOptions o = options(true);
  o.netvlad = (dir_ / "model.pth.tar").string();
  build_map(dir_ / "ref", map(), o);
  fs::rename(dir_ / "model.pth.tar", dir_ / "moved.pth.tar");
  const Map opened = Map::open(map());
  EXPECT_NE(test::error_of([&] { Localizer(opened, {.mode = MatchMode::PatchNetVlad}); }).find("model.pth.tar"),
            std::string::npos);
  const Localizer moved(opened, {.top_n = 1, .mode = MatchMode::PatchNetVlad, .netvlad = (dir_ / "moved.pth.tar").string()});
  EXPECT_TRUE(moved.localize(image_list("query_images.txt")[0]).known());
  EXPECT_NE(test::error_of([&] { Localizer(opened, {.mode = MatchMode::NetVlad, .netvlad = config_file()}); })
                .find("come from another checkpoint"),
            std::string::npos);
}

TEST_F(NetVladModes, ADamagedPatchDescriptorFailsNamingTheFrameWhenItIsRead) {
  build_map(dir_ / "ref", map(), options(true));
  test::run_sql(map(), "UPDATE netvlad_patches SET patches = substr(patches, 1, 100) WHERE name = 'flower.jpg'");
  const Map opened = Map::open(map());  // opening does not read them
  const MapStore store = MapStore::open(map(), MapStore::Mode::ReadOnly);
  EXPECT_TRUE(store.patch_descriptors(0, 128).has_value());
  EXPECT_NE(test::error_of([&] { store.patch_descriptors(2, 128); }).find("frame 'flower.jpg': patch descriptors are 100 bytes"),
            std::string::npos);
}

TEST_F(NetVladModes, JointWithPatchNetVladTakesItsTopOneAndItsWeightedScoreOfEveryReference) {
  build_map(dir_ / "ref", map(), options(true));
  const std::vector<fs::path> index = image_list("index_images.txt"), queries = image_list("query_images.txt");
  const std::vector<PatchNetVladQueryMatch> expected = official_matches();
  const Map opened = Map::open(map());
  // One candidate: the semantic matches are mostly outside Patch-NetVLAD's candidates, and their
  // S_pat is computed all the same.
  const Localizer joint(opened, {.mode = MatchMode::Joint, .local_source = LocalSource::PatchNetVlad,
                                 .patchnetvlad_candidates = 1});
  const Localizer semantic(opened, {.mode = MatchMode::Semantic});
  const std::vector<ImageInput> frames(queries.begin(), queries.end());
  const Matrix joint_scores = joint.scores(frames), semantic_scores = semantic.scores(frames);
  for (std::size_t q = 0; q < queries.size(); ++q) {
    SCOPED_TRACE(queries[q].string());
    auto s_pat = [&](int row) {
      const auto position = std::ranges::find(expected[q].netvlad, row) - expected[q].netvlad.begin();
      return -expected[q].scores[position].weighted;
    };
    // Each frame on its own: Ŝ_pat divides by its own I_p's S_pat, I_p being NetVLAD's first.
    const double max = s_pat(expected[q].netvlad[0]);
    ASSERT_GT(max, 0);
    for (int r = 0; r < 4; ++r)
      EXPECT_NEAR(joint_scores.row(q)[r] - semantic_scores.row(q)[r], s_pat(r) / max, 1e-5) << r;
  }
  EXPECT_NE(test::error_of([&] { Localizer(opened, {.mode = MatchMode::Joint, .local_source = LocalSource::File}); })
                .find("LocalizerOptions::local_source: file needs LocalizerOptions::local_scores"),
            std::string::npos);
}

TEST_F(NetVladModes, CompareGivesThePapersRowsOnAMapWithNetVladDescriptors) {
  build_map(dir_ / "ref", map(), options(true));
  const Sequence queries = read_sequence(query_folder());
  const Localizer localizer(Map::open(map()));
  std::vector<std::string> names;
  const std::vector<MethodResult> all = compare_modes(localizer, queries);
  for (const auto& [name, result] : all) names.push_back(name);
  EXPECT_EQ(names, (std::vector<std::string>{"semantic", "local", "joint", "clip-global", "netvlad", "patchnetvlad"}));
  const std::string table = comparison_markdown(all);
  for (const char* row : {"| netvlad", "| patchnetvlad", "| semantic", "| joint"})
    EXPECT_NE(table.find(row), std::string::npos) << row << "\n" << table;
  // The paper's four rows alone, in its order.
  const std::vector<MethodResult> paper = compare_modes(
      localizer, queries, {.modes = {MatchMode::NetVlad, MatchMode::PatchNetVlad, MatchMode::Semantic, MatchMode::Joint}});
  ASSERT_EQ(paper.size(), 4u);
  EXPECT_EQ(paper[1].first, "patchnetvlad");
  EXPECT_EQ(paper[3].first, "joint");
}

TEST_F(NetVladModes, TheCommandLineBuildsShowsAndComparesTheMap) {
  const std::string model = (test::clip_testdata() / "tiny-a").string();
  const auto built = test::run_cli({"map", "build", "--model", model, "--sequence", (dir_ / "ref").string(), "--out",
                                    map().string(), "--netvlad", checkpoint().string(), "--patchnetvlad-config",
                                    config_file()});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  EXPECT_NE(built.err.find(", NetVLAD descriptors for 4\n"), std::string::npos) << built.err;
  const auto info = test::run_cli({"map", "info", map().string()});
  EXPECT_NE(info.out.find("netvlad        4 of 4 frames, " + config_file()), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("patch storage  0.15 MB per frame (0.60 MB in all), float32, read per frame when matched\n"),
            std::string::npos)
      << info.out;
  const auto compared = test::run_cli({"eval", "--compare", "--map", map().string(), "--sequence",
                                       query_folder().string(), "--out-dir", (dir_ / "eval").string()});
  ASSERT_EQ(compared.exit_code, 0) << compared.err;
  for (const char* row : {"| netvlad |", "| patchnetvlad |", "| semantic |", "| joint |"})
    EXPECT_NE(compared.out.find(row), std::string::npos) << row << "\n" << compared.out;
}


TEST_F(NetVladModes, MapPartsMergeWithTheirDescriptorsIntoTheMapOfOneBuild) {
  build_map(dir_ / "ref", map(), options(true));
  std::vector<fs::path> parts;
  for (const char* shard : {"0/2", "1/2"}) {
    MapBuildOptions o = options(true);
    o.shard = shard;
    parts.push_back(dir_ / ("part" + std::to_string(parts.size()) + ".fmloc"));
    build_map(dir_ / "ref", parts.back(), o);
  }
  // The name hash gives shard 1 none of the four frames: a part without frames merges all the same.
  ASSERT_EQ(map_info(parts[1]).frames, 0);
  const fs::path merged = dir_ / "merged.fmloc";
  merge_maps(parts, merged);
  EXPECT_EQ(map_info(merged).with_netvlad, 4);
  EXPECT_EQ(map_info(merged).patch_descriptor_bytes, map_info(map()).patch_descriptor_bytes);
  const Localizer one(Map::open(map()), {.top_n = 4, .mode = MatchMode::PatchNetVlad});
  const Localizer parted(Map::open(merged), {.top_n = 4, .mode = MatchMode::PatchNetVlad});
  for (const fs::path& query : image_list("query_images.txt")) {
    const std::vector<ReferenceMatch> a = one.localize(query).matches, b = parted.localize(query).matches;
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].reference, b[i].reference);
      EXPECT_EQ(a[i].score, b[i].score);
    }
  }

  // A part whose frames have no NetVLAD descriptors is not of the same build.
  MapBuildOptions plain = options(false);
  plain.shard = "0/2";
  build_map(dir_ / "ref", dir_ / "plain.fmloc", plain);
  const std::vector<fs::path> mixed = {dir_ / "plain.fmloc", parts[0]};
  EXPECT_NE(test::error_of([&] { merge_maps(mixed, dir_ / "mixed.fmloc"); }).find("NetVLAD descriptors"),
            std::string::npos);
}

// Two maps of the index images' halves rank as the map of all four, in the NetVLAD modes and the
// joint rule with Patch-NetVLAD's S_pat; each match names its map.
TEST_F(NetVladModes, SeveralMapsRankAsTheMapOfAllTheirFrames) {
  build_map(dir_ / "ref", map(), options(true));
  const std::vector<fs::path> index = image_list("index_images.txt");
  for (int half = 0; half < 2; ++half) {
    const fs::path folder = dir_ / ("half" + std::to_string(half));
    fs::create_directories(folder);
    std::string poses = "image,tx,ty,tz,qx,qy,qz,qw\n";
    for (int i = 2 * half; i < 2 * half + 2; ++i) {
      test::copy_file(index[i], folder / index[i].filename());
      poses += index[i].filename().string() + "," + std::to_string(i) + ",0,0,0,0,0,1\n";
    }
    test::write_bytes(folder / "poses.csv", poses);
    build_map(folder, dir_ / ("half" + std::to_string(half) + ".fmloc"), options(true));
  }
  const std::vector<Map> halves = {Map::open(dir_ / "half0.fmloc"), Map::open(dir_ / "half1.fmloc")};
  const Map whole = Map::open(map());
  const std::vector<fs::path> queries = image_list("query_images.txt");
  std::vector<ImageInput> frames(queries.begin(), queries.end());
  const LocalizerOptions modes[] = {{.top_n = 4, .mode = MatchMode::NetVlad},
                                    {.top_n = 4, .mode = MatchMode::PatchNetVlad},
                                    {.top_n = 4, .mode = MatchMode::Joint, .local_source = LocalSource::PatchNetVlad}};
  for (const LocalizerOptions& o : modes) {
    const Localizer several(halves, o), one(whole, o);
    Trajectory a(several), b(one);
    a.localize(frames);
    b.localize(frames);
    const std::vector<Localization> x = a.whole(), y = b.whole();
    ASSERT_EQ(x.size(), y.size());
    for (std::size_t q = 0; q < x.size(); ++q) {
      ASSERT_EQ(x[q].matches.size(), y[q].matches.size());
      ASSERT_FALSE(y[q].matches.empty());
      for (std::size_t r = 0; r < y[q].matches.size(); ++r) {
        const ReferenceMatch &m = x[q].matches[r], &n = y[q].matches[r];
        EXPECT_EQ(m.reference, n.reference) << match_mode_name(o.mode) << " query " << q << " rank " << r;
        EXPECT_EQ(m.score, n.score) << match_mode_name(o.mode) << " query " << q << " rank " << r;
        const bool first_half = m.reference == index[0].filename() || m.reference == index[1].filename();
        EXPECT_EQ(m.map, first_half ? "half0.fmloc" : "half1.fmloc");
      }
    }
  }
}

}  // namespace
}  // namespace fmloc
