// Patch-NetVLAD's matching against the official feature_match.py run on the official features
// (testdata/patchnetvlad, README sections 8 and 9).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "fmloc/patchnetvlad.hpp"
#include "io/npy.hpp"
#include "patchnetvlad/match.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

fs::path data_dir() { return test::testdata("patchnetvlad"); }

PatchNetVladConfig reference_config(const std::string& name) {
  return read_patchnetvlad_config(data_dir() / "configs" / (name + ".ini"));
}

std::vector<std::string> list_stems(const std::string& list) {
  std::ifstream in(data_dir() / list);
  std::vector<std::string> stems;
  for (std::string line; std::getline(in, line);) stems.push_back(fs::path(line).stem().string());
  return stems;
}

struct Array {
  std::vector<std::uint64_t> shape;
  std::vector<double> values;
};
Array load(const fs::path& file) {
  const NpyFile npy(file);
  Array a{npy.header().shape, {}};
  for (std::size_t i = 0; i < npy.header().elements(); ++i) a.values.push_back(npy.value(i));
  return a;
}

// The features of one image, mapped.
struct Features {
  std::vector<NpyFile> files;
  std::vector<PatchFeatures> views;
};
Features patch_features(const fs::path& folder, const std::string& stem, const PatchNetVladConfig& config) {
  Features f;
  for (const int p : config.patch_sizes) f.files.emplace_back(folder / ("patchfeats_psize" + std::to_string(p) + "_" + stem + ".npy"));
  for (const NpyFile& file : f.files)
    f.views.push_back({reinterpret_cast<const float*>(file.data()), static_cast<int>(file.header().shape[0]),
                       static_cast<int>(file.header().shape[1])});
  return f;
}

class PatchNetVladMatch : public testing::TestWithParam<std::string> {
 protected:
  fs::path ref() const { return data_dir() / "reference" / GetParam(); }
  PatchNetVladConfig config() const { return reference_config(GetParam()); }
};

TEST_P(PatchNetVladMatch, KeypointGridsAreTheOfficialOnes) {
  for (std::size_t p = 0; p < config().patch_sizes.size(); ++p) {
    const int size = config().patch_sizes[p];
    const PatchGrid grid = patchnetvlad_patch_grid(config(), size, config().strides[p]);
    const Array keypoints = load(ref() / ("keypoints_psize" + std::to_string(size) + ".npy"));
    const Array indices = load(ref() / ("indices_psize" + std::to_string(size) + ".npy"));
    const std::size_t n = grid.x.size();
    ASSERT_EQ(keypoints.shape, (std::vector<std::uint64_t>{2, n}));
    ASSERT_EQ(indices.shape, keypoints.shape);
    for (std::size_t k = 0; k < n; ++k) {
      ASSERT_EQ(grid.x[k], keypoints.values[k]) << size << " " << k;
      ASSERT_EQ(grid.y[k], keypoints.values[n + k]) << size << " " << k;
      ASSERT_EQ(grid.j[k], indices.values[k]) << size << " " << k;
      ASSERT_EQ(grid.i[k], indices.values[n + k]) << size << " " << k;
    }
  }
}

TEST_P(PatchNetVladMatch, NetVladCandidatesAreFaissOnes) {
  const NpyFile q(ref() / "query/globalfeats.npy"), x(ref() / "index/globalfeats.npy");
  const int nq = static_cast<int>(q.header().shape[0]), nx = static_cast<int>(x.header().shape[0]);
  const int k = std::min(nx, config().candidates());
  const NearestRows nearest = nearest_l2(reinterpret_cast<const float*>(q.data()), nq,
                                         reinterpret_cast<const float*>(x.data()), nx,
                                         static_cast<int>(q.header().shape[1]), k);
  const Array rows = load(ref() / "netvlad_candidates.npy"), l2 = load(ref() / "netvlad_l2sq.npy");
  ASSERT_EQ(rows.shape, (std::vector<std::uint64_t>{static_cast<std::uint64_t>(nq), static_cast<std::uint64_t>(k)}));
  for (std::size_t n = 0; n < rows.values.size(); ++n) {
    EXPECT_EQ(nearest.rows[n], rows.values[n]) << n;
    EXPECT_NEAR(nearest.l2sq[n], l2.values[n], 1e-6 * std::max(1.0, l2.values[n])) << n;
  }
}

// The mutual matches of every pair are the official ones, and RANSAC and spatialApproximator on the
// official run's own matches score exactly as it did (OpenCV 4.6's RANSAC seeds itself per call, so
// the same points in the same order give the same inliers).
TEST_P(PatchNetVladMatch, MutualsAndMatcherScoresAreTheOfficialOnes) {
  const auto queries = list_stems("query_images.txt"), index = list_stems("index_images.txt");
  const Array candidates = load(ref() / "netvlad_candidates.npy"), raw = load(ref() / "scores_raw.npy");
  const bool ransac = config().matcher == PatchMatcher::ransac;
  const Array inliers = ransac ? load(ref() / "ransac_inliers.npy") : Array{};
  const std::size_t nc = candidates.shape[1], sizes = config().patch_sizes.size();
  for (std::size_t q = 0; q < queries.size(); ++q)
    for (std::size_t c = 0; c < nc; ++c)
      for (std::size_t p = 0; p < sizes; ++p) {
        const int size = config().patch_sizes[p];
        const std::string& candidate = index[static_cast<std::size_t>(candidates.values[q * nc + c])];
        const Array mutual = load(ref() / "mutual_nn" / (queries[q] + "__" + candidate + "__psize" + std::to_string(size) + ".npy"));
        MutualMatches matches;
        const std::size_t n = mutual.shape[1];
        for (std::size_t m = 0; m < n; ++m) {
          matches.index.push_back(static_cast<int>(mutual.values[m]));
          matches.query.push_back(static_cast<int>(mutual.values[n + m]));
        }
        // Our own mutual matches are the same, in the same order.
        const Features qf = patch_features(ref() / "query", queries[q], config());
        const Features xf = patch_features(ref() / "index", candidate, config());
        const MutualMatches ours = mutual_nearest_neighbours(qf.views[p], xf.views[p]);
        EXPECT_EQ(ours.index, matches.index) << queries[q] << " " << candidate << " " << size;
        EXPECT_EQ(ours.query, matches.query) << queries[q] << " " << candidate << " " << size;
        const PatchGrid grid = patchnetvlad_patch_grid(config(), size, config().strides[p]);
        const int patches = static_cast<int>(grid.x.size());
        const std::size_t at = (q * nc + c) * sizes + p;
        if (ransac) {
          int count = -1;
          const double score = ransac_score(grid, config().strides[p], matches, patches, count);
          EXPECT_EQ(count, inliers.values[at]) << queries[q] << " " << candidate << " " << size;
          EXPECT_EQ(score, raw.values[at]) << queries[q] << " " << candidate << " " << size;
        } else {
          EXPECT_EQ(spatial_score(grid, matches, patches), raw.values[at]) << queries[q] << " " << candidate;
        }
      }
}

// The whole reranking on the official features. The dot products are formed as the reference's
// sgemm forms them (one float32 fused multiply-add chain each), so every mutual count is exact here
// (the README allows 2 either way) and with them RANSAC's inliers and every score; the rankings
// are the official ones (README 9.1's two fragile positions of `speed` included).
TEST_P(PatchNetVladMatch, RerankingIsTheOfficialOne) {
  const auto queries = list_stems("query_images.txt"), index = list_stems("index_images.txt");
  const Array candidates = load(ref() / "netvlad_candidates.npy"), raw = load(ref() / "scores_raw.npy");
  const Array counts = load(ref() / "mutual_nn_counts.npy"), normalized = load(ref() / "scores_normalized.npy");
  const Array ranking = load(ref() / "patchnetvlad_ranking.npy");
  const bool ransac = config().matcher == PatchMatcher::ransac;
  const Array inliers = ransac ? load(ref() / "ransac_inliers.npy") : Array{};
  const std::size_t nc = candidates.shape[1], sizes = config().patch_sizes.size();
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const Features query = patch_features(ref() / "query", queries[q], config());
    std::vector<Features> cands;
    std::vector<PatchFeatures> views;
    for (std::size_t c = 0; c < nc; ++c) {
      cands.push_back(patch_features(ref() / "index", index[static_cast<std::size_t>(candidates.values[q * nc + c])], config()));
      views.insert(views.end(), cands.back().views.begin(), cands.back().views.end());
    }
    const std::vector<PatchNetVladScore> scores = score_patchnetvlad_candidates(config(), query.views, views);
    for (std::size_t c = 0; c < nc; ++c) {
      double weighted = 0;
      for (std::size_t p = 0; p < sizes; ++p) {
        const std::size_t at = (q * nc + c) * sizes + p;
        EXPECT_EQ(scores[c].mutuals[p], counts.values[at]) << queries[q] << " " << c << " " << p;
        if (ransac) EXPECT_EQ(scores[c].inliers[p], inliers.values[at]) << queries[q] << " " << c << " " << p;
        EXPECT_EQ(scores[c].raw[p], raw.values[at]) << queries[q] << " " << c << " " << p;
        weighted += config().patch_weights[p] * scores[c].raw[p];
      }
      EXPECT_DOUBLE_EQ(scores[c].weighted, weighted);
      EXPECT_NEAR(scores[c].normalized, normalized.values[q * nc + c], 1e-12) << queries[q] << " " << c;
    }
    const std::vector<int> order = patchnetvlad_order(scores);
    for (std::size_t r = 0; r < nc; ++r)
      EXPECT_EQ(candidates.values[q * nc + static_cast<std::size_t>(order[r])], ranking.values[q * nc + r])
          << queries[q] << " rank " << r;
  }
}

std::string file_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// fmloc patchnetvlad match on the reference image lists.
test::CommandResult run_match(const std::string& config, const fs::path& query_features, const fs::path& index_features,
                              const fs::path& out) {
  return test::run_cli({"patchnetvlad", "match", "--patchnetvlad-config", config, "--query-images",
                        (data_dir() / "query_images.txt").string(), "--index-images",
                        (data_dir() / "index_images.txt").string(), "--query-features", query_features.string(),
                        "--index-features", index_features.string(), "--out", out.string(), "--threads", "2"});
}

// fmloc patchnetvlad match as feature_match.py was run: byte-identical predictions.
TEST_P(PatchNetVladMatch, CommandWritesTheOfficialPredictions) {
  const test::TempDir out;
  const test::CommandResult r = run_match((data_dir() / "configs" / (GetParam() + ".ini")).string(), ref() / "query",
                                          ref() / "index", out / "results");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"NetVLAD_predictions.txt", "PatchNetVLAD_predictions.txt"})
    EXPECT_EQ(file_text(out / "results" / name), file_text(ref() / "results" / name)) << name;
  // The scores file: a header, then every candidate of every query, best first.
  const std::string csv = file_text(out / "results" / "PatchNetVLAD_scores.csv");
  const std::string header = GetParam() == "performance"
                                 ? "query,reference,score_psize2,score_psize5,score_psize8,weighted_score,normalized_score\n"
                                 : "query,reference,score_psize5,weighted_score,normalized_score\n";
  EXPECT_TRUE(csv.starts_with(header)) << csv;
  EXPECT_EQ(std::ranges::count(csv, '\n'), 1 + 3 * 4);
  EXPECT_NE(csv.find("\nimages/q_tokyo_crop.png,images/tokyo_db.png,"), std::string::npos) << csv;
  // Its z-scores read back as the official ones, in the reranked order.
  const Array normalized = load(ref() / "scores_normalized.npy"), ranking = load(ref() / "patchnetvlad_ranking.npy");
  const Array candidates = load(ref() / "netvlad_candidates.npy");
  std::vector<double> expected;
  for (std::size_t q = 0; q < 3; ++q)
    for (std::size_t r = 0; r < 4; ++r)
      for (std::size_t c = 0; c < 4; ++c)
        if (candidates.values[q * 4 + c] == ranking.values[q * 4 + r]) expected.push_back(normalized.values[q * 4 + c]);
  std::size_t line = 0;
  for (std::size_t at = csv.find('\n'); at + 1 < csv.size(); at = csv.find('\n', at + 1), ++line) {
    const std::size_t end = csv.find('\n', at + 1), comma = csv.rfind(',', end);
    EXPECT_EQ(std::stod(csv.substr(comma + 1, end - comma - 1)), expected.at(line)) << line;
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, PatchNetVladMatch, testing::Values("performance", "speed", "storage"));

TEST(PatchNetVladMatchCommand, NamesAMissingFeatureFile) {
  const test::TempDir dir;
  const fs::path ref = data_dir() / "reference" / "storage";
  fs::create_directories(dir / "index");
  test::copy_file(ref / "index" / "globalfeats.npy", dir / "index" / "globalfeats.npy");
  const test::CommandResult r = run_match("storage", ref / "query", dir / "index", dir / "out");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("patchfeats_psize5_"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out" / "PatchNetVLAD_predictions.txt"));
}

TEST(PatchNetVladMatchCommand, RefusesFeaturesOfAnotherGrid) {
  // speed's 400x300 features against storage's 640x480 keypoint grid.
  const fs::path ref = data_dir() / "reference" / "speed";
  const test::TempDir dir;
  const test::CommandResult r = run_match("storage", ref / "query", ref / "index", dir / "out");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("have 294 patches; the keypoint grid of [feature_match] 640x480 has 936"), std::string::npos) << r.err;
}

TEST(PatchNetVladScore, RefusesAConfigurationWithoutPatches) {
  PatchNetVladConfig config = reference_config("storage");
  config.pooling = "netvlad";
  EXPECT_EQ(test::error_of([&] { score_patchnetvlad_candidates(config, {}, {}); }),
            "PatchNetVladConfig::pooling is 'netvlad': reranking needs patchnetvlad's patch features");
  config = reference_config("storage");
  config.patch_weights = {0.5, 0.5};
  EXPECT_NE(test::error_of([&] { score_patchnetvlad_candidates(config, {}, {}); }).find("patch_weights"), std::string::npos);
}

TEST(PatchNetVladNormalise, ZeroStandardDeviationContributesNothing) {
  // Two patch sizes; the second scores every candidate alike.
  const std::vector<double> raw = {-3, -1, -1, -1, -2, -1};
  const std::vector<double> z = normalised_scores(raw, 2, std::vector<double>{0.5, 0.5});
  ASSERT_EQ(z.size(), 3u);
  // First size: mean -2, population std sqrt(2/3).
  const double s = std::sqrt(2.0 / 3);
  EXPECT_DOUBLE_EQ(z[0], 0.5 * (-1 / s));
  EXPECT_DOUBLE_EQ(z[1], 0.5 * (1 / s));
  EXPECT_DOUBLE_EQ(z[2], 0.0);
  for (const double v : normalised_scores(std::vector<double>{-0.5}, 1, std::vector<double>{1})) EXPECT_EQ(v, 0.0);
}

TEST(PatchNetVladNormalise, TiesKeepTheNetVladOrder) {
  std::vector<PatchNetVladScore> scores(4);
  const double z[] = {0.5, -1, 0.5, -1};
  for (int c = 0; c < 4; ++c) scores[c].normalized = z[c];
  EXPECT_EQ(patchnetvlad_order(scores), (std::vector<int>{1, 3, 0, 2}));
}

TEST(PatchNetVladNormalise, SumsAsNumpyDoes) {
  // Pairwise summation differs from a left-to-right sum for these: eight partial sums, then pairs.
  std::vector<double> v(200);
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = 1.0 / (k + 1) * (k % 3 == 0 ? 1e8 : 1);
  const auto pairwise = [&](std::size_t begin, std::size_t n) {
    double r[8] = {};
    std::size_t k = 0;
    for (; k < n - n % 8; k += 8)
      for (int u = 0; u < 8; ++u) r[u] += v[begin + k + u];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; k < n; ++k) s += v[begin + k];
    return s;
  };
  EXPECT_EQ(numpy_sum(v.data(), 100), pairwise(0, 100));
  // 200 = 96 + 104 halves.
  EXPECT_EQ(numpy_sum(v.data(), 200), pairwise(0, 96) + pairwise(96, 104));
  EXPECT_EQ(numpy_sum(v.data(), 5), (((v[0] + v[1]) + v[2]) + v[3]) + v[4]);
}

TEST(PatchNetVladMutual, FirstIndexOnTiesAndNanIsNearest) {
  // Two query patches, three index patches, 2 dimensions. Index patches 0 and 1 are the same
  // vector: both tie for query patch 0, which takes the first.
  const float q[] = {1, 0,   // dimension 0 of query patches 0, 1
                     0, 1};  // dimension 1
  const float d[] = {1, 1, 0,
                     0, 0, 1};
  const MutualMatches m = mutual_nearest_neighbours({q, 2, 2}, {d, 2, 3});
  EXPECT_EQ(m.index, (std::vector<int>{0, 2}));
  EXPECT_EQ(m.query, (std::vector<int>{0, 1}));
  // A NaN distance (2 - 2 q.d < 0 for a dot product above 1) is the nearest.
  // Index patch 1 is at NaN from query patch 0, which therefore takes it.
  const float big[] = {0, 2, 0, 0};
  const MutualMatches n = mutual_nearest_neighbours({q, 2, 2}, {big, 2, 2});
  EXPECT_EQ(n.index, (std::vector<int>{1}));
  EXPECT_EQ(n.query, (std::vector<int>{0}));
}

}  // namespace
}  // namespace fmloc
