#include "match/score_matrix.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>
#include <unordered_map>

#include "fmloc/error.hpp"
#include "io/csv.hpp"
#include "fmloc/files.hpp"
#include "io/npy.hpp"

namespace fmloc {

namespace fs = std::filesystem;

namespace {

// Why a value of the file cannot be a score, or nothing.
std::optional<std::string> value_problem(double value, const ScoreMatrixOptions& options) {
  const char* what = options.are_distances ? "distance" : "score";
  if (!std::isfinite(value)) return fmt::format("{} {} is not finite", what, value);
  if (value < 0) return fmt::format("{} {} is negative ({}s are >= 0)", what, value, what);
  return std::nullopt;
}

double as_similarity(double value, const ScoreMatrixOptions& options) {
  return options.are_distances ? 1 / (1 + value) : value;
}

std::unordered_map<std::string_view, int> index_of(std::span<const std::string> names) {
  std::unordered_map<std::string_view, int> index;
  for (std::size_t i = 0; i < names.size(); ++i) index.emplace(names[i], static_cast<int>(i));
  return index;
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
    throw Error(fmt::format("{}: shape {}, expected ({}, {}): queries × references{}", file.string(),
                            header.shape_text(), rows, columns, transposed ? " (the array is transposed)" : ""));
  }
  ScoreMatrix matrix{static_cast<int>(rows), static_cast<int>(columns), {}};
  matrix.values.resize(rows * columns);
  for (std::size_t q = 0; q < rows; ++q)
    for (std::size_t r = 0; r < columns; ++r) {
      const double value = npy.value(header.fortran_order ? r * rows + q : q * columns + r);
      if (const auto problem = value_problem(value, options))
        throw Error(fmt::format("{}: element [{}, {}] (query {}, reference {}): {}", file.string(), q, r,
                                as_quoted(query_names[q]), as_quoted(reference_names[r]), *problem));
      matrix.values[q * columns + r] = as_similarity(value, options);
    }
  return matrix;
}

// ---- CSV --------------------------------------------------------------------------------------

ScoreMatrix read_csv(const fs::path& file, std::span<const std::string> query_names,
                     std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  const std::vector<Record> records = parse_csv(read_file(file), file);
  if (records.empty()) throw Error(file.string() + ": empty (expected a header row of reference image names)");
  const Record& header = records.front();
  const auto reference_index = index_of(reference_names);
  const auto query_index = index_of(query_names);

  // column_reference[c]: the reference of CSV column c (c >= 1).
  std::vector<int> column_reference(header.fields.size(), -1);
  std::vector<int> reference_column(reference_names.size(), 0);  // 1-based CSV column, 0: none yet
  for (std::size_t c = 1; c < header.fields.size(); ++c) {
    const Location where{file, header.line};
    const std::string& name = header.fields[c];
    const auto it = reference_index.find(name);
    if (it == reference_index.end()) where.fail(fmt::format("column {}: reference {} is not a frame of the map", c + 1, as_quoted(name)));
    int& column = reference_column[it->second];
    if (column) where.fail(fmt::format("reference {} names columns {} and {}", as_quoted(name), column, c + 1));
    column = static_cast<int>(c + 1);
    column_reference[c] = it->second;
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
    const auto it = query_index.find(name);
    if (it == query_index.end()) where.fail("query " + as_quoted(name) + " is not in the query sequence");
    int& line = query_line[it->second];
    if (line) where.fail(fmt::format("query {} has a second row (first on line {})", as_quoted(name), line));
    line = record.line;
    double* row = matrix.values.data() + static_cast<std::size_t>(it->second) * reference_names.size();
    for (std::size_t c = 1; c < record.fields.size(); ++c) {
      const std::string column = fmt::format("column {} ({})", c + 1, as_quoted(header.fields[c]));
      const double value = parse_number(record.fields[c], column, where);
      if (const auto problem = value_problem(value, options)) where.fail(column + ": " + *problem);
      row[column_reference[c]] = as_similarity(value, options);
    }
  }
  if (std::ranges::find(query_line, 0) != query_line.end())
    throw Error(file.string() + ": no row for query " + first_missing(query_names, query_line));
  return matrix;
}

}  // namespace

bool is_npy(const fs::path& file) {
  std::string extension = file.extension().string();
  std::ranges::transform(extension, extension.begin(), [](char c) { return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c; });
  return extension == ".npy";
}

std::vector<std::string> score_matrix_queries(const fs::path& file) {
  const std::vector<Record> records = parse_csv(read_file(file), file);
  std::vector<std::string> queries;
  for (const Record& record : std::span(records).subspan(std::min<std::size_t>(1, records.size())))
    if (!record.fields.empty()) queries.push_back(record.fields[0]);
  return queries;
}

ScoreMatrix read_score_matrix(const fs::path& file, std::span<const std::string> query_names,
                              std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  return is_npy(file) ? read_npy(file, query_names, reference_names, options)
                      : read_csv(file, query_names, reference_names, options);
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
    matrix.values.push_back(as_similarity(values[i], options));
  }
  return matrix;
}

}  // namespace fmloc
