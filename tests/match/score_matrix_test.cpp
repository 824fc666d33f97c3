#include "match/score_matrix.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

const std::vector<std::string> kQueries = {"q1.jpg", "q2.jpg"};
const std::vector<std::string> kReferences = {"r1.jpg", "r,2.jpg", "r3.jpg"};
// kValues[q][r], exact in binary and in float32.
const std::vector<std::vector<double>> kValues = {{0.5, 1.25, 0}, {2, 0.125, 7}};

ScoreMatrix read(const fs::path& file, const ScoreMatrixOptions& options = {}) {
  return read_score_matrix(file, kQueries, kReferences, options);
}

std::string read_error(const fs::path& file, const ScoreMatrixOptions& options = {}) {
  const std::string message = test::error_of([&] { read(file, options); });
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  return message;
}

void expect_values(const ScoreMatrix& matrix, const std::vector<std::vector<double>>& expected) {
  ASSERT_EQ(matrix.queries, static_cast<int>(expected.size()));
  ASSERT_EQ(matrix.references, static_cast<int>(expected[0].size()));
  ASSERT_EQ(matrix.values.size(), expected.size() * expected[0].size());
  for (int q = 0; q < matrix.queries; ++q)
    for (int r = 0; r < matrix.references; ++r) EXPECT_EQ(matrix.at(q, r), expected[q][r]) << q << ", " << r;
}

// A .npy file exactly as the format specification lays it out: the magic string, the version, the
// header length (2 bytes in 1.0, 4 in 2.0 and 3.0, little-endian), then the header dict padded with
// spaces and ended by \n so that the data starts at a multiple of 64.
std::string npy(const std::string& dict, const std::string& data, int major = 1) {
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  const std::size_t preamble = 8 + length_bytes;
  std::string header = dict;
  while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += static_cast<char>(major);
  out += '\0';
  for (std::size_t k = 0; k < length_bytes; ++k) out += static_cast<char>((header.size() >> (8 * k)) & 0xff);
  return out + header + data;
}

std::string npy_dict(const std::string& descr, bool fortran_order, const std::string& shape) {
  return "{'descr': '" + descr + "', 'fortran_order': " + (fortran_order ? "True" : "False") + ", 'shape': " + shape +
         ", }";
}

// The values of kValues-like rows as raw little-endian T, in C or Fortran order.
template <typename T>
std::string raw(const std::vector<std::vector<double>>& values, bool fortran_order) {
  std::string out;
  const std::size_t rows = values.size(), columns = values[0].size();
  for (std::size_t i = 0; i < rows * columns; ++i) {
    const std::size_t q = fortran_order ? i % rows : i / columns, r = fortran_order ? i / rows : i % columns;
    const T v = static_cast<T>(values[q][r]);
    char bytes[sizeof v];
    std::memcpy(bytes, &v, sizeof v);
    out.append(bytes, sizeof v);
  }
  return out;
}

TEST(ScoreMatrixNpyTest, ReadsFloat64InCOrder) {
  TempDir dir;
  test::write_bytes(dir / "s.npy", npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(kValues, false)));
  EXPECT_EQ(npy(npy_dict("<f8", false, "(2, 3)"), "").size() % 64, 0u);
  expect_values(read(dir / "s.npy"), kValues);
}

TEST(ScoreMatrixNpyTest, ReadsFloat32InFortranOrder) {
  TempDir dir;
  test::write_bytes(dir / "s.npy", npy(npy_dict("<f4", true, "(2, 3)"), raw<float>(kValues, true)));
  expect_values(read(dir / "s.npy"), kValues);
  // Read as C order, the same bytes are another matrix: the order is honoured, not guessed.
  test::write_bytes(dir / "c.npy", npy(npy_dict("<f4", false, "(2, 3)"), raw<float>(kValues, true)));
  expect_values(read(dir / "c.npy"), {{0.5, 2, 1.25}, {0.125, 0, 7}});
}

TEST(ScoreMatrixNpyTest, ReadsFormatVersions2And3KeysInAnyOrderAndAnyExtensionCase) {
  TempDir dir;
  const std::string dict = "{\"shape\": (2,3), \"fortran_order\": False, \"descr\": \"<f8\"}";
  test::write_bytes(dir / "v2.NPY", npy(dict, raw<double>(kValues, false), 2));
  expect_values(read(dir / "v2.NPY"), kValues);
  test::write_bytes(dir / "v3.Npy", npy(dict, raw<double>(kValues, false), 3));
  expect_values(read(dir / "v3.Npy"), kValues);
}

TEST(ScoreMatrixNpyTest, ReadsIntegerArrays) {
  TempDir dir;
  const std::vector<std::vector<double>> counts = {{3, 0, 255}, {17, 1, 42}};
  test::write_bytes(dir / "u1.npy", npy(npy_dict("|u1", false, "(2, 3)"), raw<std::uint8_t>(counts, false)));
  expect_values(read(dir / "u1.npy"), counts);
  test::write_bytes(dir / "i4.npy", npy(npy_dict("<i4", true, "(2, 3)"), raw<std::int32_t>(counts, true)));
  expect_values(read(dir / "i4.npy"), counts);
  test::write_bytes(dir / "i8.npy", npy(npy_dict("<i8", false, "(2, 3)"), raw<std::int64_t>(counts, false)));
  expect_values(read(dir / "i8.npy"), counts);
  test::write_bytes(dir / "u2.npy", npy(npy_dict("<u2", false, "(2, 3)"), raw<std::uint16_t>(counts, false)));
  expect_values(read(dir / "u2.npy"), counts);
}

TEST(ScoreMatrixNpyTest, ConvertsDistances) {
  TempDir dir;
  test::write_bytes(dir / "d.npy", npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(kValues, false)));
  std::vector<std::vector<double>> similarities = kValues;
  for (auto& row : similarities)
    for (double& v : row) v = 1 / (1 + v);
  const ScoreMatrix matrix = read(dir / "d.npy", {.are_distances = true});
  expect_values(matrix, similarities);
  EXPECT_EQ(matrix.at(0, 2), 1.0);  // distance 0
  EXPECT_EQ(matrix.at(1, 0), 1.0 / 3);
}

TEST(ScoreMatrixNpyTest, RejectsWrongShapes) {
  TempDir dir;
  const std::string file = (dir / "s.npy").string();
  const auto error_for_shape = [&](const std::string& shape, std::size_t values) {
    test::write_bytes(dir / "s.npy", npy(npy_dict("<f8", false, shape), std::string(values * 8, '\0')));
    return read_error(dir / "s.npy");
  };
  EXPECT_EQ(error_for_shape("(2, 4)", 8), file + ": shape (2, 4), expected (2, 3): queries × references");
  EXPECT_EQ(error_for_shape("(3, 2)", 6),
            file + ": shape (3, 2), expected (2, 3): queries × references (the array is transposed)");
  EXPECT_EQ(error_for_shape("(6,)", 6), file + ": shape (6,), expected (2, 3): queries × references (a 1-D array of "
                                               "listed pairs needs their pairs file)");
  EXPECT_EQ(error_for_shape("(1, 2, 3)", 6), file + ": shape (1, 2, 3), expected (2, 3): queries × references");
}

TEST(ScoreMatrixNpyTest, RejectsTruncatedAndOverlongFiles) {
  TempDir dir;
  const std::string file = (dir / "s.npy").string();
  const std::string whole = npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(kValues, false));
  test::write_bytes(dir / "s.npy", whole.substr(0, whole.size() - 1));
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": 47 bytes of data, a (2, 3) array of 8-byte values has 48 (truncated)");
  test::write_bytes(dir / "s.npy", whole + "x");
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": 49 bytes of data, a (2, 3) array of 8-byte values has 48");
  test::write_bytes(dir / "s.npy", whole.substr(0, 40));
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": truncated .npy header");
  test::write_bytes(dir / "s.npy", whole.substr(0, 9));
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": truncated .npy header");
  test::write_bytes(dir / "s.npy", whole.substr(0, 3));
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": not a .npy file (no \\x93NUMPY magic)");
  test::write_bytes(dir / "s.npy", "");
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": not a .npy file (no \\x93NUMPY magic)");
  test::write_bytes(dir / "s.npy", "q,r1.jpg\n");
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": not a .npy file (no \\x93NUMPY magic)");
  EXPECT_NE(read_error(dir / "absent.npy").find((dir / "absent.npy").string()), std::string::npos);
}

TEST(ScoreMatrixNpyTest, RejectsUnsupportedHeaders) {
  struct Case {
    std::string dict, problem;
  };
  const std::vector<Case> cases = {
      {npy_dict(">f8", false, "(2, 3)"), "is big-endian, which fmloc does not read"},
      {npy_dict("<f2", false, "(2, 3)"), "dtype \"<f2\" is not supported"},
      {npy_dict("|b1", false, "(2, 3)"), "dtype \"|b1\" is not supported"},
      {npy_dict("<c16", false, "(2, 3)"), "dtype \"<c16\" is not supported"},
      {npy_dict("<U8", false, "(2, 3)"), "dtype \"<U8\" is not supported"},
      {"{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (2, 3), }", "expected a string"},
      {"{'descr': '<f8', 'shape': (2, 3), }", "lacks one of 'descr', 'fortran_order', 'shape'"},
      {"{'descr': '<f8', 'fortran_order': 0, 'shape': (2, 3), }", "expected True or False"},
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), 'extra': 1}", "unknown key \"extra\""},
      {"{'descr': '<f8', 'fortran_order': False, 'shape': (2, x), }", "expected a dimension"},
      {"'descr': '<f8'", "expected '{'"},
  };
  TempDir dir;
  const std::string file = (dir / "s.npy").string();
  for (const Case& c : cases) {
    SCOPED_TRACE(c.dict);
    test::write_bytes(dir / "s.npy", npy(c.dict, raw<double>(kValues, false)));
    const std::string message = read_error(dir / "s.npy");
    EXPECT_EQ(message.rfind(file + ": .npy header \"", 0), 0u) << message;
    EXPECT_NE(message.find(c.problem), std::string::npos) << message;
  }
  std::string version4 = npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(kValues, false));
  version4[6] = 4;
  test::write_bytes(dir / "s.npy", version4);
  EXPECT_EQ(read_error(dir / "s.npy"), file + ": .npy format version 4.0 (fmloc reads 1.0, 2.0 and 3.0)");
}

TEST(ScoreMatrixNpyTest, RejectsNegativeAndNonFiniteValues) {
  TempDir dir;
  const std::string file = (dir / "s.npy").string();
  std::vector<std::vector<double>> values = kValues;
  values[1][2] = -0.5;
  test::write_bytes(dir / "s.npy", npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(values, false)));
  EXPECT_EQ(read_error(dir / "s.npy"),
            file + ": element [1, 2] (query \"q2.jpg\", reference \"r3.jpg\"): score -0.5 is negative (scores are >= 0)");
  EXPECT_EQ(read_error(dir / "s.npy", {.are_distances = true}),
            file +
                ": element [1, 2] (query \"q2.jpg\", reference \"r3.jpg\"): distance -0.5 is negative (distances are "
                ">= 0)");
  values = kValues;
  values[0][1] = std::numeric_limits<double>::quiet_NaN();
  test::write_bytes(dir / "s.npy", npy(npy_dict("<f4", true, "(2, 3)"), raw<float>(values, true)));
  EXPECT_EQ(read_error(dir / "s.npy"),
            file + ": element [0, 1] (query \"q1.jpg\", reference \"r,2.jpg\"): score nan is not finite");
  values[0][1] = std::numeric_limits<double>::infinity();
  test::write_bytes(dir / "s.npy", npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(values, false)));
  EXPECT_NE(read_error(dir / "s.npy").find("score inf is not finite"), std::string::npos);
  std::vector<std::vector<double>> negative_ints = {{1, 2, 3}, {4, -5, 6}};
  test::write_bytes(dir / "i.npy", npy(npy_dict("<i4", false, "(2, 3)"), raw<std::int32_t>(negative_ints, false)));
  EXPECT_NE(read_error(dir / "i.npy").find("element [1, 1]"), std::string::npos);
}

TEST(ScoreMatrixCsvTest, ReadsRowsAndColumnsInAnyOrder) {
  TempDir dir;
  test::write_bytes(dir / "s.csv",
                    "\xEF\xBB\xBFquery,r3.jpg,\"r,2.jpg\",r1.jpg\r\n"
                    "\r\n"
                    "q2.jpg,7,0.125,2\r\n"
                    "\"q1.jpg\",0,1.25,5e-1\r\n");
  expect_values(read(dir / "s.csv"), kValues);
}

TEST(ScoreMatrixCsvTest, HeaderCornerIsAnyText) {
  TempDir dir;
  test::write_bytes(dir / "s.txt", ",r1.jpg,\"r,2.jpg\",r3.jpg\nq1.jpg,0.5,1.25,0\nq2.jpg,2,0.125,7\n");
  expect_values(read(dir / "s.txt"), kValues);
}

TEST(ScoreMatrixCsvTest, ConvertsDistances) {
  TempDir dir;
  test::write_bytes(dir / "d.csv", "q,r1.jpg,\"r,2.jpg\",r3.jpg\nq1.jpg,0,1,3\nq2.jpg,0.25,9,4\n");
  expect_values(read(dir / "d.csv", {.are_distances = true}), {{1, 0.5, 0.25}, {0.8, 0.1, 0.2}});
}

TEST(ScoreMatrixCsvTest, ErrorsNameFileLineAndName) {
  struct Case {
    std::string text, problem;
  };
  const std::string header = "q,r1.jpg,\"r,2.jpg\",r3.jpg\n";
  const std::vector<Case> cases = {
      {"q,r1.jpg,\"r,2.jpg\",r4.jpg\n", ":1: column 4: reference \"r4.jpg\" is not a frame of the map"},
      {"q,r1.jpg,r3.jpg,r1.jpg\n", ":1: reference \"r1.jpg\" names columns 2 and 4"},
      {"q,r1.jpg\n", ":1: no column for reference \"r,2.jpg\" and 1 more"},
      {"q,r1.jpg,r3.jpg\n", ":1: no column for reference \"r,2.jpg\""},
      {header + "q1.jpg,1,2,3\nq9.jpg,1,2,3\n", ":3: query \"q9.jpg\" is not in the query sequence"},
      {header + "q1.jpg,1,2,3\nq2.jpg,1,2,3\nq1.jpg,1,2,3\n", ":4: query \"q1.jpg\" has a second row (first on line 2)"},
      {header + "q1.jpg,1,2,3\nq2.jpg,1,2\n", ":3: 3 fields, the header has 4"},
      {header + "q1.jpg,1,2,3\nq2.jpg,1,x,3\n", ":3: column 3 (\"r,2.jpg\") \"x\" is not a number"},
      {header + "q1.jpg,1,2,3\nq2.jpg,1,,3\n", ":3: column 3 (\"r,2.jpg\") \"\" is not a number"},
      {header + "q1.jpg,1,2,nan\nq2.jpg,1,2,3\n", ":2: column 4 (\"r3.jpg\") \"nan\" is not finite"},
      {header + "q1.jpg,1,2,3\nq2.jpg,-1,2,3\n",
       ":3: column 2 (\"r1.jpg\"): score -1 is negative (scores are >= 0)"},
      {header + "q2.jpg,1,2,3\n", ": no row for query \"q1.jpg\""},
      {header, ": no row for query \"q1.jpg\" and 1 more"},
      {"", ": empty (expected a header row of reference image names)"},
  };
  TempDir dir;
  const std::string file = (dir / "s.csv").string();
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    test::write_bytes(dir / "s.csv", c.text);
    EXPECT_EQ(read_error(dir / "s.csv"), file + c.problem);
  }
}

TEST(ScoreMatrixCsvTest, NamesNeedNotBeUniqueAcrossQueriesAndReferences) {
  // A query that is also a reference image (the same file name in both folders) is no conflict.
  TempDir dir;
  test::write_bytes(dir / "s.csv", "query,a.jpg,b.jpg\nb.jpg,1,0.5\na.jpg,0.25,1\n");
  const std::vector<std::string> names = {"a.jpg", "b.jpg"};
  const ScoreMatrix matrix = read_score_matrix(dir / "s.csv", names, names);
  expect_values(matrix, {{0.25, 1}, {1, 0.5}});
}

// The listed pairs of a matrix, as (query, reference, S_pat), by query then reference.
std::vector<std::tuple<int, int, double>> listed_pairs(const ScoreMatrix& matrix) {
  EXPECT_TRUE(matrix.listed);
  std::vector<std::tuple<int, int, double>> pairs;
  for (int q = 0; q < matrix.queries; ++q)
    for (const int r : matrix.listed_references(q)) pairs.emplace_back(q, r, *matrix.find(q, r));
  return pairs;
}

TEST(ScoreMatrixPairsTest, ACsvOfListedPairsHasScoresForThemAlone) {
  TempDir dir;
  test::write_bytes(dir / "s.csv", "query,reference,score\nq2.jpg,r3.jpg,7\nq1.jpg,\"r,2.jpg\",0.5\nq2.jpg,r1.jpg,0\n");
  const ScoreMatrix matrix = read(dir / "s.csv");
  EXPECT_EQ(listed_pairs(matrix), (std::vector<std::tuple<int, int, double>>{{0, 1, 0.5}, {1, 0, 0}, {1, 2, 7}}));
  EXPECT_FALSE(matrix.find(0, 0).has_value());  // not listed: no score
  EXPECT_TRUE(matrix.listed_references(0).size() == 1 && matrix.listed_references(0)[0] == 1);
  EXPECT_EQ(score_matrix_queries(dir / "s.csv"), (std::vector<std::string>{"q2.jpg", "q1.jpg"}));
}

// Other programs name images by the paths they read them from: a name matches a frame by its last
// components, else by its file name, as in results files; a file name two frames share is an error.
TEST(ScoreMatrixPairsTest, PathsMatchFramesByTheirLastComponents) {
  TempDir dir;
  const std::vector<std::string> queries = {"a/q1.jpg", "b/q1.jpg"};
  const std::vector<std::string> references = {"db/r1.jpg", "r2.jpg"};
  test::write_bytes(dir / "s.csv", "query,reference,score\n/data/queries/b/q1.jpg,/data/db/r1.jpg,3\n"
                                   "queries/a/q1.jpg,images/r2.jpg,1\n");
  const ScoreMatrix matrix = read_score_matrix(dir / "s.csv", queries, references);
  EXPECT_EQ(listed_pairs(matrix), (std::vector<std::tuple<int, int, double>>{{0, 1, 1}, {1, 0, 3}}));
  test::write_bytes(dir / "t.csv", "query,reference,score\nq1.jpg,r1.jpg,3\n");
  EXPECT_EQ(test::error_of([&] { read_score_matrix(dir / "t.csv", queries, references); }),
            (dir / "t.csv").string() + ":2: \"q1.jpg\" is ambiguous: by its file name it is any of the query frames "
            "\"a/q1.jpg\" and \"b/q1.jpg\"");
}

TEST(ScoreMatrixPairsTest, LowerIsBetterBecomesTheMaximumMinusTheScore) {
  // Patch-NetVLAD's scores are negative, lower better: S_pat = max - s, the max over the file.
  TempDir dir;
  test::write_bytes(dir / "s.csv", "query,reference,score\nq1.jpg,r1.jpg,-0.5\nq1.jpg,r3.jpg,-2\nq2.jpg,r1.jpg,-1.25\n");
  EXPECT_EQ(listed_pairs(read(dir / "s.csv", {.lower_is_better = true})),
            (std::vector<std::tuple<int, int, double>>{{0, 0, 0}, {0, 2, 1.5}, {1, 0, 0.75}}));
  EXPECT_EQ(read_error(dir / "s.csv"), (dir / "s.csv").string() + ":2: score: score -0.5 is negative (scores are >= 0)");
  // A full matrix too.
  test::write_bytes(dir / "m.npy", npy(npy_dict("<f8", false, "(2, 3)"), raw<double>(kValues, false)));
  expect_values(read(dir / "m.npy", {.lower_is_better = true}), {{6.5, 5.75, 7}, {5, 6.875, 0}});
}

// hloc's pairs format as pairs_from_retrieval.py writes it: "\n".join(" ".join([i, j]) ...), one
// pair a line, no header; the .npy holds one score per line in that order.
TEST(ScoreMatrixPairsTest, A1DNpyTakesItsPairsFromAPairsFile) {
  TempDir dir;
  test::write_bytes(dir / "pairs.txt", "q1.jpg r3.jpg\nq1.jpg r1.jpg\nq2.jpg r1.jpg");
  test::write_bytes(dir / "s.npy", npy(npy_dict("<f4", false, "(3,)"), raw<float>({{0.5, 2, 7}}, false)));
  const ScoreMatrix matrix = read(dir / "s.npy", {.pairs = dir / "pairs.txt"});
  EXPECT_EQ(listed_pairs(matrix), (std::vector<std::tuple<int, int, double>>{{0, 0, 2}, {0, 2, 0.5}, {1, 0, 7}}));
  EXPECT_EQ(score_matrix_queries(dir / "s.npy", dir / "pairs.txt"), (std::vector<std::string>{"q1.jpg", "q2.jpg"}));
  const ScoreMatrix distances = read(dir / "s.npy", {.are_distances = true, .pairs = dir / "pairs.txt"});
  EXPECT_EQ(*distances.find(1, 0), 1.0 / 8);
}

TEST(ScoreMatrixPairsTest, ErrorsNameFileLineAndName) {
  TempDir dir;
  const fs::path csv = dir / "s.csv", pairs = dir / "pairs.txt", scores = dir / "s.npy";
  const auto csv_error = [&](const std::string& text) {
    test::write_bytes(csv, "query,reference,score\n" + text);
    return read_error(csv);
  };
  EXPECT_EQ(csv_error("q1.jpg,r1.jpg,1\nq1.jpg,r1.jpg,2\n"),
            csv.string() + ":3: the pair is listed twice (first on line 2)");
  EXPECT_EQ(csv_error("q9.jpg,r1.jpg,1\n"), csv.string() + ":2: query \"q9.jpg\" is not in the query sequence");
  EXPECT_EQ(csv_error("q1.jpg,r9.jpg,1\n"), csv.string() + ":2: reference \"r9.jpg\" is not a frame of the map");
  EXPECT_EQ(csv_error("q1.jpg,r1.jpg\n"), csv.string() + ":2: 2 fields, the header has 3");
  EXPECT_EQ(csv_error("q1.jpg,r1.jpg,x\n"), csv.string() + ":2: score \"x\" is not a number");

  const std::string three = raw<double>({{1, 2, 3}}, false);
  test::write_bytes(scores, npy(npy_dict("<f8", false, "(3,)"), three));
  test::write_bytes(pairs, "q1.jpg r1.jpg\nq2.jpg r1.jpg\n");
  EXPECT_EQ(read_error(scores, {.pairs = pairs}),
            scores.string() + ": shape (3,), expected (2,): one score for each of the 2 pairs of " + pairs.string());
  test::write_bytes(pairs, "q1.jpg r1.jpg\n\nq2.jpg r1.jpg extra\nq2.jpg r3.jpg\n");
  EXPECT_EQ(read_error(scores, {.pairs = pairs}),
            pairs.string() + ":3: 3 fields, expected 2 (query reference, as hloc writes pairs)");
  test::write_bytes(pairs, "q1.jpg r1.jpg\nq2.jpg r1.jpg\nq1.jpg r1.jpg\n");
  EXPECT_EQ(read_error(scores, {.pairs = pairs}), pairs.string() + ":3: the pair is listed twice (first on line 1)");
  test::write_bytes(pairs, "q1.jpg r1.jpg\nq2.jpg r1.jpg\nq2.jpg r3.jpg\n");
  test::write_bytes(scores, npy(npy_dict("<f8", false, "(3,)"), raw<double>({{1, -2, 3}}, false)));
  EXPECT_EQ(read_error(scores, {.pairs = pairs}),
            scores.string() + ": element [1] (line 2 of " + pairs.string() + "): score -2 is negative (scores are >= 0)");
  EXPECT_EQ(read_error(scores),
            scores.string() + ": shape (3,), expected (2, 3): queries × references (a 1-D array of listed pairs needs "
                              "their pairs file)");
  test::write_bytes(csv, "query,reference,score\n");
  EXPECT_EQ(read_error(csv, {.pairs = pairs}),
            csv.string() + ": a pairs file (" + pairs.string() +
                ") goes with a 1-D .npy of their scores; a CSV names its pairs itself");
}

}  // namespace
}  // namespace fmloc
