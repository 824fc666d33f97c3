#include "match/score_matrix.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>
#include <unordered_set>

#include "fmloc/core.hpp"
#include "io/csv.hpp"
#include "io/frame_names.hpp"
#include "io/npy.hpp"

namespace fmloc {

namespace fs = std::filesystem;

namespace {

// Why a value of the file cannot be a score, or nothing.
std::optional<std::string> value_problem(double value, const ScoreMatrixOptions& options) {
  const char* what = options.are_distances ? "distance" : "score";
  if (!std::isfinite(value)) return fmt::format("{} {} is not finite", what, value);
  if (value < 0 && !options.lower_is_better) return fmt::format("{} {} is negative ({}s are >= 0)", what, value, what);
  return std::nullopt;
}

// The file's values as S_pat >= 0, higher is better: 1 / (1 + d) for distances, max - s where
// lower is better.
void orient(std::vector<double>& values, const std::string& source, const ScoreMatrixOptions& options) {
  if (options.are_distances) {
    for (double& v : values) v = 1 / (1 + v);
  } else if (options.lower_is_better && !values.empty()) {
    const auto [min, max] = std::ranges::minmax(values);
    if (!std::isfinite(max - min))
      throw Error(fmt::format("{}: the scores from {} to {} span more than a double holds", source, min, max));
    for (double& v : values) v = max - v;
  }
}

// The frame a name in the file names, as in results files (io/frame_names.hpp); -1: none.
int find_frame(const FrameNames& frames, const std::string& name, const Location& where) {
  const auto index = frames.find(name, fmt::format("{}:{}", where.file.string(), where.line));
  return index ? static_cast<int>(*index) : -1;
}

FrameNames frame_names(std::span<const std::string> names, std::string what) {
  return FrameNames(std::vector<std::string>(names.begin(), names.end()), std::move(what));
}

// The first of the names whose flag is unset, and how many more there are, for messages.
std::string first_missing(std::span<const std::string> names, const std::vector<int>& seen) {
  const auto first = std::ranges::find(seen, 0);
  const auto more = std::count(first, seen.end(), 0) - 1;
  std::string text = as_quoted(names[first - seen.begin()]);
  if (more > 0) text += fmt::format(" and {} more", more);
  return text;
}

// ---- .npy -------------------------------------------------------------------------------------

ScoreMatrix read_npy(const fs::path& file, std::span<const std::string> query_names,
                     std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  const NpyFile npy(file);
  const NpyHeader& header = npy.header();
  const std::uint64_t rows = query_names.size(), columns = reference_names.size();
  if (header.shape != std::vector<std::uint64_t>{rows, columns}) {
    const bool transposed = header.shape == std::vector<std::uint64_t>{columns, rows};
    const char* why = transposed ? " (the array is transposed)"
                      : header.shape.size() == 1 ? " (a 1-D array of listed pairs needs their pairs file)"
                                                 : "";
    throw Error(fmt::format("{}: shape {}, expected ({}, {}): queries × references{}", file.string(),
                            header.shape_text(), rows, columns, why));
  }
  ScoreMatrix matrix{static_cast<int>(rows), static_cast<int>(columns), {}};
  matrix.values.resize(rows * columns);
  for (std::size_t q = 0; q < rows; ++q)
    for (std::size_t r = 0; r < columns; ++r) {
      const double value = npy.value(header.fortran_order ? r * rows + q : q * columns + r);
      if (const auto problem = value_problem(value, options))
        throw Error(fmt::format("{}: element [{}, {}] (query {}, reference {}): {}", file.string(), q, r,
                                as_quoted(query_names[q]), as_quoted(reference_names[r]), *problem));
      matrix.values[q * columns + r] = value;
    }
  orient(matrix.values, file.string(), options);
  return matrix;
}

// ---- CSV --------------------------------------------------------------------------------------

ScoreMatrix read_csv(const std::vector<Record>& records, const fs::path& file, std::span<const std::string> query_names,
                     std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  if (records.empty()) throw Error(file.string() + ": empty (expected a header row of reference image names)");
  const Record& header = records.front();
  const FrameNames references = frame_names(reference_names, "reference");
  const FrameNames queries = frame_names(query_names, "query");

  // column_reference[c]: the reference of CSV column c (c >= 1).
  std::vector<int> column_reference(header.fields.size(), -1);
  std::vector<int> reference_column(reference_names.size(), 0);  // 1-based CSV column, 0: none yet
  for (std::size_t c = 1; c < header.fields.size(); ++c) {
    const Location where{file, header.line};
    const std::string& name = header.fields[c];
    const int reference = find_frame(references, name, where);
    if (reference < 0) where.fail(fmt::format("column {}: reference {} is not a frame of the map", c + 1, as_quoted(name)));
    int& column = reference_column[reference];
    if (column) where.fail(fmt::format("reference {} names columns {} and {}", as_quoted(name), column, c + 1));
    column = static_cast<int>(c + 1);
    column_reference[c] = reference;
  }
  if (std::ranges::find(reference_column, 0) != reference_column.end())
    Location{file, header.line}.fail("no column for reference " + first_missing(reference_names, reference_column));

  ScoreMatrix matrix{static_cast<int>(query_names.size()), static_cast<int>(reference_names.size()), {}};
  matrix.values.resize(query_names.size() * reference_names.size());
  std::vector<int> query_line(query_names.size(), 0);
  for (const Record& record : std::span(records).subspan(1)) {
    const Location where{file, record.line};
    if (record.fields.size() != header.fields.size())
      where.fail(fmt::format("{} fields, the header has {}", record.fields.size(), header.fields.size()));
    const std::string& name = record.fields[0];
    const int query = find_frame(queries, name, where);
    if (query < 0) where.fail("query " + as_quoted(name) + " is not in the query sequence");
    int& line = query_line[query];
    if (line) where.fail(fmt::format("query {} has a second row (first on line {})", as_quoted(name), line));
    line = record.line;
    double* row = matrix.values.data() + static_cast<std::size_t>(query) * reference_names.size();
    for (std::size_t c = 1; c < record.fields.size(); ++c) {
      const std::string column = fmt::format("column {} ({})", c + 1, as_quoted(header.fields[c]));
      const double value = parse_number(record.fields[c], column, where);
      if (const auto problem = value_problem(value, options)) where.fail(column + ": " + *problem);
      row[column_reference[c]] = value;
    }
  }
  if (std::ranges::find(query_line, 0) != query_line.end())
    throw Error(file.string() + ": no row for query " + first_missing(query_names, query_line));
  orient(matrix.values, file.string(), options);
  return matrix;
}

// ---- Listed pairs ------------------------------------------------------------------------------

// The pairs of a file that lists some, in file order, with the line of each.
struct ListedPair {
  int line, query, reference;
  double score;
};

// Checks the pairs and stores them by query and reference.
ScoreMatrix listed_matrix(std::vector<ListedPair> pairs, const fs::path& file, std::size_t queries,
                          std::size_t references, const ScoreMatrixOptions& options) {
  std::ranges::stable_sort(pairs, {}, [](const ListedPair& p) { return std::pair(p.query, p.reference); });
  ScoreMatrix matrix{static_cast<int>(queries), static_cast<int>(references), {}};
  matrix.listed = true;
  matrix.listed_start.assign(queries + 1, 0);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const ListedPair& p = pairs[i];
    // The sort is stable: of two equal pairs the first in the file comes first.
    if (i > 0 && pairs[i - 1].query == p.query && pairs[i - 1].reference == p.reference)
      Location{file, p.line}.fail(fmt::format("the pair is listed twice (first on line {})", pairs[i - 1].line));
    ++matrix.listed_start[p.query + 1];
    matrix.listed_reference.push_back(p.reference);
    matrix.listed_score.push_back(p.score);
  }
  for (std::size_t q = 0; q < queries; ++q) matrix.listed_start[q + 1] += matrix.listed_start[q];
  orient(matrix.listed_score, file.string(), options);
  return matrix;
}

// A listed pair's names, found among the queries and references.
struct PairNames {
  FrameNames queries, references;

  PairNames(std::span<const std::string> query_names, std::span<const std::string> reference_names)
      : queries(frame_names(query_names, "query")), references(frame_names(reference_names, "reference")) {}

  std::pair<int, int> find(const std::string& query, const std::string& reference, const Location& where) const {
    const int q = find_frame(queries, query, where);
    if (q < 0) where.fail("query " + as_quoted(query) + " is not in the query sequence");
    const int r = find_frame(references, reference, where);
    if (r < 0) where.fail("reference " + as_quoted(reference) + " is not a frame of the map");
    return {q, r};
  }
};

// hloc's pairs format: "query reference" per line.
std::vector<Record> read_pairs(const fs::path& pairs) {
  std::vector<Record> records = parse_words(read_file(pairs));
  for (const Record& record : records)
    if (record.fields.size() != 2)
      Location{pairs, record.line}.fail(
          fmt::format("{} fields, expected 2 (query reference, as hloc writes pairs)", record.fields.size()));
  return records;
}

ScoreMatrix read_npy_pairs(const fs::path& file, std::span<const std::string> query_names,
                           std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  const std::vector<Record> lines = read_pairs(options.pairs);
  const NpyFile npy(file);
  if (npy.header().shape != std::vector<std::uint64_t>{lines.size()})
    throw Error(fmt::format("{}: shape {}, expected ({},): one score for each of the {} pairs of {}", file.string(),
                            npy.header().shape_text(), lines.size(), lines.size(), options.pairs.string()));
  const PairNames names(query_names, reference_names);
  std::vector<ListedPair> pairs;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const Location where{options.pairs, lines[i].line};
    const auto [q, r] = names.find(lines[i].fields[0], lines[i].fields[1], where);
    const double value = npy.value(i);
    if (const auto problem = value_problem(value, options))
      throw Error(fmt::format("{}: element [{}] (line {} of {}): {}", file.string(), i, lines[i].line,
                              options.pairs.string(), *problem));
    pairs.push_back({lines[i].line, q, r, value});
  }
  return listed_matrix(std::move(pairs), options.pairs, query_names.size(), reference_names.size(), options);
}

bool is_pairs_csv(const std::vector<Record>& records) {
  return !records.empty() && records.front().fields == std::vector<std::string>{"query", "reference", "score"};
}

ScoreMatrix read_pairs_csv(const std::vector<Record>& records, const fs::path& file,
                           std::span<const std::string> query_names, std::span<const std::string> reference_names,
                           const ScoreMatrixOptions& options) {
  const PairNames names(query_names, reference_names);
  std::vector<ListedPair> pairs;
  for (const Record& record : std::span(records).subspan(1)) {
    const Location where{file, record.line};
    if (record.fields.size() != 3) where.fail(fmt::format("{} fields, the header has 3", record.fields.size()));
    const auto [q, r] = names.find(record.fields[0], record.fields[1], where);
    const double value = parse_number(record.fields[2], "score", where);
    if (const auto problem = value_problem(value, options)) where.fail("score: " + *problem);
    pairs.push_back({record.line, q, r, value});
  }
  return listed_matrix(std::move(pairs), file, query_names.size(), reference_names.size(), options);
}

}  // namespace

bool is_npy(const fs::path& file) {
  std::string extension = file.extension().string();
  std::ranges::transform(extension, extension.begin(), [](char c) { return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c; });
  return extension == ".npy";
}

std::optional<double> ScoreMatrix::find(int q, int r) const {
  if (!listed) return at(q, r);
  const std::span<const int> row = listed_references(q);
  const auto it = std::ranges::lower_bound(row, r);
  if (it == row.end() || *it != r) return std::nullopt;
  return listed_score[listed_start[q] + (it - row.begin())];
}

std::span<const int> ScoreMatrix::listed_references(int q) const {
  if (!listed) return {};
  return std::span(listed_reference).subspan(listed_start[q], listed_start[q + 1] - listed_start[q]);
}

std::vector<std::string> score_matrix_queries(const fs::path& file, const fs::path& pairs) {
  std::vector<Record> records;
  if (!pairs.empty()) {
    records = read_pairs(pairs);
  } else if (!is_npy(file)) {
    records = parse_csv(read_file(file), file);
    if (!records.empty()) records.erase(records.begin());  // the header
  }
  std::vector<std::string> queries;
  std::unordered_set<std::string_view> seen;
  for (const Record& record : records)
    if (!record.fields.empty() && seen.insert(record.fields[0]).second) queries.push_back(record.fields[0]);
  return queries;
}

ScoreMatrix read_score_matrix(const fs::path& file, std::span<const std::string> query_names,
                              std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  if (is_npy(file))
    return options.pairs.empty() ? read_npy(file, query_names, reference_names, options)
                                 : read_npy_pairs(file, query_names, reference_names, options);
  if (!options.pairs.empty())
    throw Error(fmt::format("{}: a pairs file ({}) goes with a 1-D .npy of their scores; a CSV names its pairs itself",
                            file.string(), options.pairs.string()));
  const std::vector<Record> records = parse_csv(read_file(file), file);
  return is_pairs_csv(records) ? read_pairs_csv(records, file, query_names, reference_names, options)
                               : read_csv(records, file, query_names, reference_names, options);
}

ScoreMatrix score_matrix_of(std::span<const float> values, int queries, int references, const std::string& source,
                            const ScoreMatrixOptions& options) {
  if (static_cast<std::size_t>(queries) * static_cast<std::size_t>(references) != values.size())
    throw Error(fmt::format("{}: {} values, expected {} queries x {} references", source, values.size(), queries,
                            references));
  ScoreMatrix matrix{queries, references, {}};
  matrix.values.reserve(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (const auto problem = value_problem(values[i], options))
      throw Error(fmt::format("{}: row {}, column {}: {}", source, i / references + 1, i % references + 1, *problem));
    matrix.values.push_back(values[i]);
  }
  orient(matrix.values, source, options);
  return matrix;
}

}  // namespace fmloc
