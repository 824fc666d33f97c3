// The field's results files, each written here exactly as its tool writes it (the tool's source is
// cited at each test), read by fmloc eval --results-format.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "eval/results_evaluation.hpp"
#include "fmloc/core.hpp"
#include "fmloc/results.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::TempDir;

// "query rank reference" per row.
std::string pairs_of(const ResultsFile& results) {
  std::string text;
  for (const ResultRow& row : results.rows)
    text += row.query + " " + std::to_string(row.rank) + " " + row.reference.value_or("?") + "\n";
  return text;
}

std::filesystem::path shared_dir() {
  const char* dir = std::getenv("FMLOC_SHARED_DIR");
  return dir ? dir : "/work/shared";
}

// Patch-NetVLAD's own output (feature_match.py write_kapture_output, github:QVPR/Patch-NetVLAD):
// "# kapture format: 1.0", "# query_image, map_image", then query_full_path + ', ' + ref_image_name.
TEST(ResultsFormats, PatchNetVladPredictionsAsItWroteThem) {
  const std::filesystem::path file =
      shared_dir() / "testdata/patchnetvlad/reference/performance/results/PatchNetVLAD_predictions.txt";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << file << " is not here";
  EXPECT_EQ(detect_results_format(file), ResultsFormat::PatchNetVlad);
  const ResultsFile results = read_results(file);
  EXPECT_EQ(results.format, ResultsFormat::PatchNetVlad);
  ASSERT_FALSE(results.rows.empty());
  // 12 lines after the two # lines: every query's ranks count 1, 2, ... in file order.
  EXPECT_EQ(results.rows.size(), 12u);
  EXPECT_EQ(results.rows.front().rank, 1);
  EXPECT_EQ(results.rows.front().query.find(' '), std::string::npos);
  EXPECT_EQ(results.rows.front().reference->find(' '), std::string::npos);
  for (std::size_t i = 1; i < results.rows.size(); ++i)
    EXPECT_EQ(results.rows[i].rank,
              results.rows[i].query == results.rows[i - 1].query ? results.rows[i - 1].rank + 1 : 1);
}

TEST(ResultsFormats, PatchNetVladRanksInFileOrder) {
  TempDir dir;
  test::write_bytes(dir / "NetVLAD_predictions.txt",
                    "# kapture format: 1.0\n# query_image, map_image\n"
                    "queries/q1.jpg, database/d3.jpg\nqueries/q1.jpg, database/d1.jpg\nqueries/q2.jpg, database/d2.jpg\n");
  EXPECT_EQ(pairs_of(read_results(dir / "NetVLAD_predictions.txt")),
            "queries/q1.jpg 1 database/d3.jpg\n"
            "queries/q1.jpg 2 database/d1.jpg\n"
            "queries/q2.jpg 1 database/d2.jpg\n");
  test::write_bytes(dir / "bad.txt", "# kapture format: 1.0\n# query_image, map_image\nq1.jpg d1.jpg\n");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "bad.txt"); }),
            (dir / "bad.txt").string() + ":3: 1 fields, expected 2 (Patch-NetVLAD's \"query, map\")");
}

// kapture-localization's tools/kapture_compute_image_pairs.py: table_to_file(fid, image_pairs,
// header='# query_image, map_image, score'), and kapture/io/csv.py table_to_file writes
// KAPTURE_FORMAT_1 ("# kapture format: 1.1"), the header, then ', '.join(row) per pair. Its
// reader get_ordered_pairs_from_file (kapture_localization/utils/pairsfile.py) ranks by score.
TEST(ResultsFormats, KapturePairsRankByScoreTheHighestFirst) {
  TempDir dir;
  test::write_bytes(dir / "pairs.txt",
                    "# kapture format: 1.1\n# query_image, map_image, score\n"
                    "query/q1.jpg, mapping/m2.jpg, 0.5\nquery/q1.jpg, mapping/m1.jpg, 0.75\n"
                    "query/q1.jpg, mapping/m3.jpg, 0.5\nquery/q2.jpg, mapping/m1.jpg, 0.25\n");
  EXPECT_EQ(detect_results_format(dir / "pairs.txt"), ResultsFormat::KapturePairs);
  const ResultsFile results = read_results(dir / "pairs.txt");
  EXPECT_EQ(pairs_of(results),
            "query/q1.jpg 1 mapping/m1.jpg\n"
            "query/q1.jpg 2 mapping/m2.jpg\n"
            "query/q1.jpg 3 mapping/m3.jpg\n"
            "query/q2.jpg 1 mapping/m1.jpg\n");
  EXPECT_EQ(results.rows.front().score, 0.75);
  test::write_bytes(dir / "bad.txt", "query/q1.jpg, mapping/m2.jpg, high\n");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "bad.txt", ResultsFormat::KapturePairs); }),
            (dir / "bad.txt").string() + ":1: score \"high\" is not a number");
}

// hloc's pairs_from_retrieval.py (github:cvg/Hierarchical-Localization): f.write("\n".join(" ".join([i, j])
// for i, j in pairs)), each query's pairs best first, no newline after the last.
TEST(ResultsFormats, HlocPairsRankInFileOrder) {
  TempDir dir;
  test::write_bytes(dir / "pairs-query-netvlad20.txt", "query/q1.jpg db/d2.jpg\nquery/q1.jpg db/d1.jpg\nquery/q2.jpg db/d1.jpg");
  EXPECT_EQ(detect_results_format(dir / "pairs-query-netvlad20.txt"), ResultsFormat::HlocPairs);
  EXPECT_EQ(pairs_of(read_results(dir / "pairs-query-netvlad20.txt")),
            "query/q1.jpg 1 db/d2.jpg\n"
            "query/q1.jpg 2 db/d1.jpg\n"
            "query/q2.jpg 1 db/d1.jpg\n");
}

// hloc's utils/io.py write_poses: f"{name} {qvec} {tvec}\n", qvec = quat[[3, 0, 1, 2]] (w x y z) and
// tvec of cam_from_world, each number str(numpy.float64).
TEST(ResultsFormats, HlocPosesBecomeCameraToWorldEstimates) {
  TempDir dir;
  // Camera-to-world: at (1, 2, 3), turned 90 degrees about z. Camera-from-world: R^T is -90
  // degrees about z (w, z = cos 45, -sin 45) and t = -R^T (1, 2, 3) = (-2, 1, -3).
  test::write_bytes(dir / "results.txt", "q1.jpg 0.7071067811865476 0.0 0.0 -0.7071067811865476 -2.0 1.0 -3.0\n");
  EXPECT_EQ(detect_results_format(dir / "results.txt"), ResultsFormat::HlocPoses);
  const ResultsFile results = read_results(dir / "results.txt");
  ASSERT_EQ(results.rows.size(), 1u);
  const ResultRow& row = results.rows.front();
  EXPECT_EQ(row.query, "q1.jpg");
  EXPECT_FALSE(row.reference);
  EXPECT_FALSE(row.pose);
  ASSERT_TRUE(row.estimate);
  const std::array<double, 3> t{1, 2, 3};
  const std::array<double, 4> q{0, 0, 0.7071067811865476, 0.7071067811865476};
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(row.estimate->t[i], t[i], 1e-12);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(row.estimate->q[i], q[i], 1e-12);
  test::write_bytes(dir / "bad.txt", "q1.jpg 2 0 0 0 0 0 0\n");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "bad.txt", ResultsFormat::HlocPoses); }),
            (dir / "bad.txt").string() + ":1: quaternion (qw, qx, qy, qz) has norm 2, not 1");
  test::write_bytes(dir / "twice.txt", "q1.jpg 1 0 0 0 0 0 0\nq1.jpg 1 0 0 0 0 0 0\n");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "twice.txt", ResultsFormat::HlocPoses); }),
            (dir / "twice.txt").string() + ":2: query \"q1.jpg\" has a pose on line 1 already");
}

// VPR-methods-evaluation's visualizations.py save_file_with_paths (github:gmberton/VPR-methods-evaluation):
// "\n".join(["Query path:", query_path + "\n", "Predictions paths:", "\n".join(preds_paths) + "\n",
// "Positives paths:", "\n".join(positives_paths) + "\n"]), to preds/f"{query_index:03d}.txt".
std::string vpr_pred_file(const std::string& query, const std::vector<std::string>& preds,
                          const std::vector<std::string>& positives) {
  const auto lines = [](const std::vector<std::string>& paths) {
    std::string text;
    for (const std::string& p : paths) text += (text.empty() ? "" : "\n") + p;
    return text;
  };
  return "Query path:\n" + query + "\n\nPredictions paths:\n" + lines(preds) + "\n\nPositives paths:\n" +
         lines(positives) + "\n";
}

TEST(ResultsFormats, VprPredsFolderInQueryOrder) {
  TempDir dir;
  std::filesystem::create_directories(dir / "preds");
  test::write_bytes(dir / "preds/001.txt", vpr_pred_file("/data/queries/q2.jpg", {"/data/database/d1.jpg"}, {}));
  test::write_bytes(dir / "preds/000.txt", vpr_pred_file("/data/queries/q1.jpg",
                                                         {"/data/database/d2.jpg", "/data/database/d1.jpg"},
                                                         {"/data/database/d1.jpg"}));
  test::write_bytes(dir / "preds/000.jpg", "not read");
  EXPECT_EQ(detect_results_format(dir / "preds"), ResultsFormat::VprPreds);
  EXPECT_EQ(pairs_of(read_results(dir / "preds")),
            "/data/queries/q1.jpg 1 /data/database/d2.jpg\n"
            "/data/queries/q1.jpg 2 /data/database/d1.jpg\n"
            "/data/queries/q2.jpg 1 /data/database/d1.jpg\n");
  test::write_bytes(dir / "preds/002.txt", "Query path:\n/data/queries/q3.jpg\nPredictions paths:\n");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "preds"); }),
            (dir / "preds/002.txt").string() + ":3: expected \"\" (VPR-methods-evaluation's preds file)");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "preds/000.txt", ResultsFormat::VprPreds); }),
            (dir / "preds/000.txt").string() + ": not a folder (results format vpr-preds)");
}

TEST(ResultsFormats, AutoTellsTheFormatsApart) {
  TempDir dir;
  const auto detect = [&](const std::string& text) {
    test::write_bytes(dir / "f", text);
    return detect_results_format(dir / "f");
  };
  EXPECT_EQ(detect("query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw\n"), ResultsFormat::Fmloc);
  EXPECT_EQ(detect("\xEF\xBB\xBFquery,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw\n"),
            ResultsFormat::Fmloc);
  EXPECT_EQ(detect("reference,query\nd.jpg,q.jpg\n"), ResultsFormat::Csv);
  EXPECT_EQ(detect("q.jpg, d.jpg\n"), ResultsFormat::PatchNetVlad);
  EXPECT_EQ(detect("q.jpg, d.jpg, 0.5\n"), ResultsFormat::KapturePairs);
  EXPECT_EQ(detect("\nq.jpg d.jpg\n"), ResultsFormat::HlocPairs);
  EXPECT_EQ(detect("q.jpg 1 0 0 0 0 0 0\n"), ResultsFormat::HlocPoses);
  EXPECT_EQ(test::error_of([&] { detect("q.jpg\n"); }),
            (dir / "f").string() +
                ": cannot tell the results format from the first line (1 fields, no comma); name it with --results-format");
  EXPECT_EQ(test::error_of([&] { detect("# only\n\n"); }),
            (dir / "f").string() + ": no results in the file (only blank or # lines)");
  EXPECT_EQ(test::error_of([&] { read_results(dir / "f", ResultsFormat::Fmloc); }),
            (dir / "f").string() +
                ": not fmloc's RESULTS.csv (its first line is not the header of fmloc localize's rows); for other "
                "predictions use --results-format csv");
}

// A VPR-datasets place: its position is the ground truth, its rotation none (identity).
Frame vpr_query(const std::string& name, double east) { return {name, name, Pose{{east, 0, 0}, {0, 0, 0, 1}}, {}}; }
MapFrame vpr_reference(const std::string& name, double east) { return {name, name, "", Pose{{east, 0, 0}, {0, 0, 0, 1}}, {}}; }

// VPR-methods-evaluation's main.py: positives are the database images within 25 m (sklearn's
// radius_neighbors, distance <= 25), and a query counts for R@N when np.any(np.isin(preds[:n],
// positives)). Hand-checked on these predictions:
//   q0 at 0:   d3 (100 m), d0 (0 m), d4       first positive at rank 2: R@5 and on
//   q1 at 50:  d2 (25 m exactly), d3          rank 1
//   q2 at 150: d3 (50 m), d4 (50 m)           no database image within 25 m: never
//   q3 at 10:  d1 (0 m), d0 (10 m)            rank 1
// R@1 = 2/4 = 50 %, R@5 = R@10 = R@20 = 3/4 = 75 %.
// A first line that is a byte-order mark alone (inside the file, where no reader skips it) has no
// fields: auto says it cannot tell (found by the results_formats fuzz target).
TEST(ResultsFormats, AFirstLineOfABomAloneIsNoFormat) {
  TempDir dir;
  test::write_bytes(dir / "bom.txt", "\n\n\xef\xbb\xbf\nq1.jpg d1.jpg\n");
  EXPECT_EQ(test::error_of([&] { detect_results_format(dir / "bom.txt"); }),
            (dir / "bom.txt").string() + ": cannot tell the results format from the first line (0 fields, no comma); "
            "name it with --results-format");
}

TEST(ResultsFormats, RecallFromPatchNetVladAndHlocEqualsVprMethodsEvaluation) {
  const Sequence queries{"/data/queries",
                         {vpr_query("@0@0@q0.jpg", 0), vpr_query("@50@0@q1.jpg", 50), vpr_query("@150@0@q2.jpg", 150),
                          vpr_query("@10@0@q3.jpg", 10)},
                         SequenceLayout::VprDatasets};
  const std::vector<MapFrame> references{vpr_reference("@0@0@d0.jpg", 0), vpr_reference("@10@0@d1.jpg", 10),
                                         vpr_reference("@25@0@d2.jpg", 25), vpr_reference("@100@0@d3.jpg", 100),
                                         vpr_reference("@200@0@d4.jpg", 200)};
  const std::vector<std::pair<std::string, std::string>> predictions{
      {"q0", "d3"}, {"q0", "d0"}, {"q0", "d4"}, {"q1", "d2"}, {"q1", "d3"},
      {"q2", "d3"}, {"q2", "d4"}, {"q3", "d1"}, {"q3", "d0"}};
  const auto path = [&](const std::string& short_name, const std::string& folder) {
    for (const Frame& f : queries.frames)
      if (f.name.ends_with(short_name + ".jpg")) return folder + f.name;
    for (const MapFrame& f : references)
      if (f.name.ends_with(short_name + ".jpg")) return folder + f.name;
    return std::string();
  };
  // Patch-NetVLAD writes its dataset's full paths; hloc its names relative to the image folder.
  std::string patchnetvlad = "# kapture format: 1.0\n# query_image, map_image\n", hloc;
  for (const auto& [q, d] : predictions) {
    patchnetvlad += path(q, "/datasets/pitts/queries/") + ", " + path(d, "/datasets/pitts/database/") + "\n";
    hloc += (hloc.empty() ? "" : "\n") + path(q, "queries/") + " " + path(d, "database/");
  }
  TempDir dir;
  test::write_bytes(dir / "PatchNetVLAD_predictions.txt", patchnetvlad);
  test::write_bytes(dir / "pairs.txt", hloc);
  const EvalOptions options{.recall_distance_m = 25, .recall_ns = {1, 5, 10, 20}};
  for (const char* file : {"PatchNetVLAD_predictions.txt", "pairs.txt"}) {
    SCOPED_TRACE(file);
    const EvalResult result = evaluate_results(references, read_results(dir / file).rows, queries, file, options);
    EXPECT_EQ(result.total.recall_pct, (std::vector<double>{50, 75, 75, 75}));
    EXPECT_FALSE(result.total.pose);  // pairs carry no pose estimate
  }
}

TEST(ResultsFormats, AVprPredsFolderMustCoverEveryQuery) {
  const Sequence queries{"/data/queries", {vpr_query("@0@0@q0.jpg", 0), vpr_query("@50@0@q1.jpg", 50)},
                         SequenceLayout::VprDatasets};
  const std::vector<MapFrame> references{vpr_reference("@0@0@d0.jpg", 0)};
  TempDir dir;
  std::filesystem::create_directories(dir / "preds");
  // --save_only_wrong_preds: q0's first prediction is right, so save_preds skipped it.
  test::write_bytes(dir / "preds/001.txt", vpr_pred_file("/data/queries/@50@0@q1.jpg", {"/data/database/@0@0@d0.jpg"}, {}));
  const ResultsFile results = read_results(dir / "preds");
  const EvalOptions options{.recall_distance_m = 25, .recall_ns = {1}, .results_format = results.format};
  EXPECT_EQ(test::error_of([&] { evaluate_results(references, results.rows, queries, "preds", options); }),
            "preds: no row for query \"@0@0@q0.jpg\" of /data/queries (VPR-methods-evaluation writes preds/ only with "
            "--num_preds_to_save N, and with --save_only_wrong_preds only for the wrong queries; Recall@N needs "
            "every query)");
}

}  // namespace
}  // namespace fmloc
