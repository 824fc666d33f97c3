#include "localize/results_file.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::TempDir;

constexpr char kResultsHeader[] = "query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw\n";

std::vector<ResultRow> read_text(const TempDir& dir, const std::string& text) {
  test::write_bytes(dir / "results.csv", text);
  return read_results_csv(dir / "results.csv");
}

std::string read_error(const TempDir& dir, const std::string& text) {
  test::write_bytes(dir / "results.csv", text);
  const std::string message = test::error_of([&] { read_results_csv(dir / "results.csv"); });
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  return message;
}

TEST(ResultsFileTest, ResultsCsvRoundTrips) {
  TempDir dir;
  const std::vector<ResultRow> rows = {
      {"q,1.jpg", 1, "r1.jpg", 1.75, 1.25, 0.5, "office, east", "chair:0.5;desk:0.25", Pose{{1, 2, 3}, {0, 0, 0, 1}}},
      {"q,1.jpg", 2, "r2.jpg", 0.5, 0.5, 0, "office, east", "chair:0.5;desk:0.25", Pose{{4, 5, 6}, {0.5, 0.5, 0.5, 0.5}}},
      {"q2.jpg", 1, std::nullopt, 0, 0, 0, "", "", std::nullopt},
  };
  write_results_csv(dir / "results.csv", rows);
  EXPECT_TRUE(read_file(dir / "results.csv").starts_with(kResultsHeader));
  const std::vector<ResultRow> read = read_results_csv(dir / "results.csv");
  ASSERT_EQ(read.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(read[i].query, rows[i].query);
    EXPECT_EQ(read[i].rank, rows[i].rank);
    EXPECT_EQ(read[i].reference, rows[i].reference);
    EXPECT_EQ(read[i].score, rows[i].score);
    EXPECT_EQ(read[i].s_obj, rows[i].s_obj);
    EXPECT_EQ(read[i].s_room, rows[i].s_room);
    EXPECT_EQ(read[i].room, rows[i].room);
    EXPECT_EQ(read[i].objects, rows[i].objects);
    ASSERT_EQ(read[i].pose.has_value(), rows[i].pose.has_value());
    if (rows[i].pose) {
      EXPECT_EQ(read[i].pose->t, rows[i].pose->t);
      EXPECT_EQ(read[i].pose->q, rows[i].pose->q);
    }
  }
}

TEST(ResultsFileTest, ResultsCsvStaysStrict) {
  TempDir dir;
  const std::string file = (dir / "results.csv").string();
  EXPECT_EQ(read_error(dir, std::string(kResultsHeader) + "q.jpg,1,r.jpg,1,1,0,office,,0,0,0,0,0,0\n"),
            file + ":2: 14 fields, expected 15");
  EXPECT_EQ(read_error(dir, std::string(kResultsHeader) + "q.jpg,0,r.jpg,1,1,0,office,,,,,,,,\n"),
            file + ":2: rank \"0\" is not a positive integer");
  EXPECT_EQ(read_error(dir, std::string(kResultsHeader) + "q.jpg,1,r.jpg,x,1,0,office,,,,,,,,\n"),
            file + ":2: score \"x\" is not a number");
}

TEST(ResultsFileTest, PredictionsTakeQueryAndReferenceInAnyOrderAndIgnoreOtherColumns) {
  TempDir dir;
  const std::vector<ResultRow> rows = read_text(dir,
                                                "\xEF\xBB\xBF"
                                                "method,reference,latency_ms,query\r\n"
                                                "netvlad,r3.jpg,12,q1.jpg\r\n"
                                                "netvlad,\"r,4.jpg\",12,q2.jpg\r\n"
                                                "netvlad,r1.jpg,12,q1.jpg\r\n"
                                                "netvlad,unknown,3,q3.jpg\r\n"
                                                "netvlad,,3,q4.jpg\r\n"
                                                "netvlad,r2.jpg,12,q1.jpg\r\n");
  ASSERT_EQ(rows.size(), 6u);
  // Ranks follow the row order of each query, also when its rows are interleaved with others'.
  const std::vector<std::string> queries = {"q1.jpg", "q2.jpg", "q1.jpg", "q3.jpg", "q4.jpg", "q1.jpg"};
  const std::vector<int> ranks = {1, 1, 2, 1, 1, 3};
  const std::vector<std::optional<std::string>> references = {"r3.jpg", "r,4.jpg", "r1.jpg",
                                                               std::nullopt, std::nullopt, "r2.jpg"};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(rows[i].query, queries[i]);
    EXPECT_EQ(rows[i].rank, ranks[i]);
    EXPECT_EQ(rows[i].reference, references[i]);
    EXPECT_EQ(rows[i].score, 0);
    EXPECT_EQ(rows[i].room, "");
    EXPECT_EQ(rows[i].objects, "");
    EXPECT_FALSE(rows[i].pose);
  }
}

TEST(ResultsFileTest, PredictionsTakeRankAndScoreColumns) {
  TempDir dir;
  const std::vector<ResultRow> rows = read_text(dir,
                                                "score,rank,query,reference\n"
                                                "0.25,2,q1.jpg,r2.jpg\n"
                                                "0.75,1,q1.jpg,r1.jpg\n"
                                                ",1,q2.jpg,unknown\n");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].rank, 2);
  EXPECT_EQ(rows[0].reference, "r2.jpg");
  EXPECT_EQ(rows[0].score, 0.25);
  EXPECT_EQ(rows[0].s_obj, 0);
  EXPECT_EQ(rows[0].s_room, 0);
  EXPECT_EQ(rows[1].rank, 1);
  EXPECT_EQ(rows[1].score, 0.75);
  EXPECT_EQ(rows[2].query, "q2.jpg");
  EXPECT_FALSE(rows[2].reference);  // refused; its empty score is not read
}

TEST(ResultsFileTest, PredictionErrorsNameFileAndLine) {
  struct Case {
    std::string text, problem;
  };
  const std::vector<Case> cases = {
      {"query,ref\nq.jpg,r.jpg\n", ":1: not a results file: the header has no reference column"},
      {"\nimage,reference\nq.jpg,r.jpg\n", ":2: not a results file: the header has no query column"},
      {"query,reference,query\nq.jpg,r.jpg,q.jpg\n", ":1: header names column query twice"},
      {"query,reference,rank\nq.jpg,r.jpg,1\nq.jpg,r2.jpg,0\n", ":3: rank \"0\" is not a positive integer"},
      {"query,reference,rank\nq.jpg,r.jpg,1.5\n", ":2: rank \"1.5\" is not a positive integer"},
      {"query,reference,rank\nq.jpg,r.jpg,\n", ":2: rank \"\" is not a positive integer"},
      {"query,reference,rank\nq.jpg,r.jpg,-1\n", ":2: rank \"-1\" is not a positive integer"},
      {"query,reference,score\nq.jpg,r.jpg,high\n", ":2: score \"high\" is not a number"},
      {"query,reference\nq.jpg,r.jpg\nq.jpg\n", ":3: 1 fields, the header has 2"},
      {"query,reference\nq.jpg,r.jpg,0.5\n", ":2: 3 fields, the header has 2"},
  };
  TempDir dir;
  const std::string file = (dir / "results.csv").string();
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string message = read_error(dir, c.text);
    EXPECT_EQ(message.rfind(file + c.problem, 0), 0u) << message;
  }
  EXPECT_EQ(read_error(dir, "\xEF\xBB\xBF\r\n"),
            file + ": empty (expected the header " + std::string(kResultsHeader, sizeof kResultsHeader - 2) +
                ", or a predictions header with query and reference columns)");
}

}  // namespace
}  // namespace fmloc
