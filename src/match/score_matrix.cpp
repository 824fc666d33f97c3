#include "match/score_matrix.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string_view>
#include <unordered_map>

#include "fmloc/error.hpp"
#include "io/csv.hpp"
#include "fmloc/files.hpp"
#include "io/mapped_file.hpp"

namespace fmloc {

namespace fs = std::filesystem;

namespace {

static_assert(std::endian::native == std::endian::little, ".npy data is read in memory order");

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

struct NpyDtype {
  char kind;  // 'f', 'i' or 'u'
  int size;   // bytes
};

struct NpyHeader {
  NpyDtype dtype{};
  bool fortran_order = false;
  std::vector<std::uint64_t> shape;
};

// The header of a .npy file is a Python dict literal such as
//   {'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }
// This reads exactly the literals NumPy writes there: strings, True/False and tuples of integers.
class NpyHeaderParser {
 public:
  NpyHeaderParser(std::string_view text, const fs::path& file) : text_(text), file_(file) {}

  NpyHeader parse() {
    NpyHeader header;
    bool has_descr = false, has_order = false, has_shape = false;
    expect('{');
    while (!accept('}')) {
      const std::string key = string();
      expect(':');
      if (key == "descr") {
        header.dtype = dtype(string());
        has_descr = true;
      } else if (key == "fortran_order") {
        header.fortran_order = boolean();
        has_order = true;
      } else if (key == "shape") {
        header.shape = shape();
        has_shape = true;
      } else {
        fail("unknown key " + as_quoted(key));
      }
      if (!accept(',')) {
        expect('}');
        break;
      }
    }
    if (!has_descr || !has_order || !has_shape) fail("lacks one of 'descr', 'fortran_order', 'shape'");
    return header;
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw Error(fmt::format("{}: .npy header {}: {}", file_.string(), as_quoted(text_), problem));
  }

  void skip_space() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\n')) ++pos_;
  }

  bool accept(char c) {
    skip_space();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }

  void expect(char c) {
    if (!accept(c)) fail(fmt::format("expected '{}' at offset {}", c, pos_));
  }

  std::string string() {
    skip_space();
    const char quote = pos_ < text_.size() ? text_[pos_] : '\0';
    if (quote != '\'' && quote != '"') fail(fmt::format("expected a string at offset {}", pos_));
    const std::size_t end = text_.find(quote, pos_ + 1);
    if (end == std::string_view::npos) fail("string never closed");
    std::string value(text_.substr(pos_ + 1, end - pos_ - 1));
    pos_ = end + 1;
    return value;
  }

  bool boolean() {
    skip_space();
    const std::string_view rest = text_.substr(pos_);
    if (rest.starts_with("True")) {
      pos_ += 4;
      return true;
    }
    if (rest.starts_with("False")) {
      pos_ += 5;
      return false;
    }
    fail(fmt::format("expected True or False at offset {}", pos_));
  }

  std::vector<std::uint64_t> shape() {
    std::vector<std::uint64_t> dims;
    expect('(');
    while (!accept(')')) {
      skip_space();
      std::uint64_t dim = 0;
      const auto [end, ec] = std::from_chars(text_.data() + pos_, text_.data() + text_.size(), dim);
      if (ec != std::errc()) fail(fmt::format("expected a dimension at offset {}", pos_));
      pos_ = end - text_.data();
      dims.push_back(dim);
      if (!accept(',')) {
        expect(')');
        break;
      }
    }
    return dims;
  }

  NpyDtype dtype(const std::string& descr) const {
    const std::string hint = "; save the array as float32 or float64, e.g. np.save(file, a.astype('<f4'))";
    if (descr.size() < 3) fail("dtype " + as_quoted(descr) + " is not supported" + hint);
    const char order = descr[0], kind = descr[1];
    int size = 0;
    const auto [end, ec] = std::from_chars(descr.data() + 2, descr.data() + descr.size(), size);
    const bool sized = ec == std::errc() && end == descr.data() + descr.size();
    if (order == '>' && sized && size > 1)
      fail("dtype " + as_quoted(descr) + " is big-endian, which fmloc does not read; save it little-endian: " +
           "np.save(file, a.astype(a.dtype.newbyteorder('<')))");
    const bool supported = sized && (order == '<' || order == '|' || (order == '>' && size == 1)) &&
                           ((kind == 'f' && (size == 4 || size == 8)) ||
                            ((kind == 'i' || kind == 'u') && (size == 1 || size == 2 || size == 4 || size == 8)));
    if (!supported) fail("dtype " + as_quoted(descr) + " is not supported" + hint);
    return {kind, size};
  }

  std::string_view text_;
  const fs::path& file_;
  std::size_t pos_ = 0;
};

template <typename T>
double load(const std::uint8_t* p) {
  T value;
  std::memcpy(&value, p, sizeof value);
  return static_cast<double>(value);
}

double load_value(const std::uint8_t* p, NpyDtype dtype) {
  switch (dtype.kind) {
    case 'f':
      return dtype.size == 4 ? load<float>(p) : load<double>(p);
    case 'i':
      switch (dtype.size) {
        case 1: return load<std::int8_t>(p);
        case 2: return load<std::int16_t>(p);
        case 4: return load<std::int32_t>(p);
        default: return load<std::int64_t>(p);
      }
    default:
      switch (dtype.size) {
        case 1: return load<std::uint8_t>(p);
        case 2: return load<std::uint16_t>(p);
        case 4: return load<std::uint32_t>(p);
        default: return load<std::uint64_t>(p);
      }
  }
}

ScoreMatrix read_npy(const fs::path& file, std::span<const std::string> query_names,
                     std::span<const std::string> reference_names, const ScoreMatrixOptions& options) {
  const MappedFile mapped(file);
  const std::uint8_t* bytes = mapped.data();
  const std::size_t size = mapped.size();
  constexpr std::string_view kMagic = "\x93NUMPY";
  if (size < kMagic.size() || std::memcmp(bytes, kMagic.data(), kMagic.size()) != 0)
    throw Error(file.string() + ": not a .npy file (no \\x93NUMPY magic)");
  if (size < 8) throw Error(file.string() + ": truncated .npy header");
  const int major = bytes[6];
  if (major < 1 || major > 3)
    throw Error(fmt::format("{}: .npy format version {}.{} (fmloc reads 1.0, 2.0 and 3.0)", file.string(), major,
                            bytes[7]));
  // Version 1.0 stores the header length in 2 bytes, 2.0 and 3.0 in 4, little-endian.
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  if (size < 8 + length_bytes) throw Error(file.string() + ": truncated .npy header");
  std::size_t header_length = 0;
  for (std::size_t k = 0; k < length_bytes; ++k) header_length |= std::size_t(bytes[8 + k]) << (8 * k);
  const std::size_t data_offset = 8 + length_bytes + header_length;
  if (data_offset > size) throw Error(file.string() + ": truncated .npy header");
  const NpyHeader header =
      NpyHeaderParser({reinterpret_cast<const char*>(bytes) + 8 + length_bytes, header_length}, file).parse();

  const std::uint64_t rows = query_names.size(), columns = reference_names.size();
  if (header.shape != std::vector<std::uint64_t>{rows, columns}) {
    std::string shape = "(";
    for (std::size_t d = 0; d < header.shape.size(); ++d)
      shape += fmt::format("{}{}", d ? ", " : "", header.shape[d]);
    shape += header.shape.size() == 1 ? ",)" : ")";
    const bool transposed = header.shape == std::vector<std::uint64_t>{columns, rows};
    throw Error(fmt::format("{}: shape {}, expected ({}, {}): queries × references{}", file.string(), shape, rows,
                            columns, transposed ? " (the array is transposed)" : ""));
  }
  const std::size_t data_size = rows * columns * header.dtype.size;
  if (size - data_offset != data_size)
    throw Error(fmt::format("{}: {} bytes of data, a ({}, {}) array of {}-byte values has {}{}", file.string(),
                            size - data_offset, rows, columns, header.dtype.size, data_size,
                            size - data_offset < data_size ? " (truncated)" : ""));

  ScoreMatrix matrix{static_cast<int>(rows), static_cast<int>(columns), {}};
  matrix.values.resize(rows * columns);
  const std::uint8_t* data = bytes + data_offset;
  for (std::size_t q = 0; q < rows; ++q)
    for (std::size_t r = 0; r < columns; ++r) {
      const std::size_t element = header.fortran_order ? r * rows + q : q * columns + r;
      const double value = load_value(data + element * header.dtype.size, header.dtype);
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
