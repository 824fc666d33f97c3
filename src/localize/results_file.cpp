#include "localize/results_file.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <map>
#include <optional>

#include "fmloc/core.hpp"
#include "io/csv.hpp"

namespace fmloc {
namespace {

constexpr std::string_view kHeader = "query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw";
constexpr std::size_t kFields = 15;
// Localizing against several maps adds a last column: the reference's map.
constexpr std::string_view kMapColumn = ",map";

bool is_header_line(std::string_view line) {
  return line == kHeader || (line.starts_with(kHeader) && line.substr(kHeader.size()) == kMapColumn);
}

int parse_rank(const std::string& text, const Location& where) {
  int rank = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), rank);
  if (ec != std::errc() || end != text.data() + text.size() || rank < 1)
    where.fail(fmt::format("rank {} is not a positive integer", as_quoted(text)));
  return rank;
}

// Where the columns of a predictions file are.
struct PredictionColumns {
  std::size_t query, reference;
  std::optional<std::size_t> rank, score;
};

PredictionColumns parse_prediction_header(const Record& header, const std::filesystem::path& file) {
  const Location where{file, header.line};
  std::map<std::string_view, std::size_t> index;
  for (std::size_t c = 0; c < header.fields.size(); ++c) {
    const std::string& name = header.fields[c];
    if ((name == "query" || name == "reference" || name == "rank" || name == "score") && !index.emplace(name, c).second)
      where.fail("header names column " + name + " twice");
  }
  for (std::string_view required : {"query", "reference"})
    if (!index.contains(required))
      where.fail(fmt::format("not a results file: the header has no {} column (expected {}, or a predictions header "
                             "with query and reference columns)",
                             required, kHeader));
  const auto optional = [&](std::string_view name) {
    const auto it = index.find(name);
    return it == index.end() ? std::nullopt : std::optional(it->second);
  };
  return {index.at("query"), index.at("reference"), optional("rank"), optional("score")};
}

std::vector<ResultRow> read_predictions(std::span<const Record> records, const std::filesystem::path& file) {
  const PredictionColumns columns = parse_prediction_header(records.front(), file);
  std::map<std::string, int> rows_of_query;  // for ranks in row order
  std::vector<ResultRow> rows;
  for (const Record& record : records.subspan(1)) {
    const Location where{file, record.line};
    const std::vector<std::string>& f = record.fields;
    if (f.size() != records.front().fields.size())
      where.fail(fmt::format("{} fields, the header has {}", f.size(), records.front().fields.size()));
    ResultRow row;
    row.query = f[columns.query];
    const int row_order = ++rows_of_query[row.query];
    row.rank = columns.rank ? parse_rank(f[*columns.rank], where) : row_order;
    const std::string& reference = f[columns.reference];
    if (!reference.empty() && reference != kUnknownReference) {
      row.reference = reference;
      if (columns.score) row.score = parse_number(f[*columns.score], "score", where);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

bool is_results_header(std::span<const std::string> fields) {
  return is_header_line(fmt::format("{}", fmt::join(fields, ",")));
}

std::string objects_field(std::span<const ObjectScore> objects, std::span<const std::string> labels) {
  std::string out;
  for (const ObjectScore& o : objects) out += fmt::format("{}{}:{}", out.empty() ? "" : ";", labels[o.label], o.score);
  return out;
}

void write_results_csv(const std::filesystem::path& file, std::span<const ResultRow> rows) {
  const bool maps = std::ranges::any_of(rows, [](const ResultRow& row) { return !row.map.empty(); });
  std::string out = std::string(kHeader) + (maps ? std::string(kMapColumn) : "") + '\n';
  for (const ResultRow& row : rows) {
    out += fmt::format("{},{},{},", csv_field(row.query), row.rank, csv_field(row.reference.value_or(std::string(kUnknownReference))));
    out += row.reference ? fmt::format("{},{},{},", row.score, row.s_obj, row.s_room) : ",,,";
    out += fmt::format("{},{},", csv_field(row.room), csv_field(row.objects));
    if (row.pose)
      out += fmt::format("{},{},{},{},{},{},{}", row.pose->t[0], row.pose->t[1], row.pose->t[2], row.pose->q[0],
                         row.pose->q[1], row.pose->q[2], row.pose->q[3]);
    else
      out += ",,,,,,";
    out += (maps ? ',' + csv_field(row.map) : "") + '\n';
  }
  write_file_atomic(file, out);
}

bool is_results_csv(const std::filesystem::path& file) {
  const std::string text = read_file(file);
  return is_header_line(text.substr(0, text.find_first_of("\r\n")));
}

std::vector<ResultRow> read_results_csv(const std::filesystem::path& file) {
  const std::vector<Record> records = parse_csv(read_file(file), file);
  if (records.empty())
    throw Error(fmt::format("{}: empty (expected the header {}, or a predictions header with query and reference "
                            "columns)",
                            file.string(), kHeader));
  if (!is_results_header(records.front().fields)) return read_predictions(records, file);
  std::vector<ResultRow> rows;
  for (std::size_t r = 1; r < records.size(); ++r) {
    const Record& record = records[r];
    const Location where{file, record.line};
    const std::vector<std::string>& f = record.fields;
    const std::size_t fields = kFields + (records.front().fields.size() > kFields);
    if (f.size() != fields) where.fail(fmt::format("{} fields, expected {}", f.size(), fields));
    ResultRow row;
    row.query = f[0];
    row.rank = parse_rank(f[1], where);
    if (f[2] != kUnknownReference) {
      row.reference = f[2];
      row.score = parse_number(f[3], "score", where);
      row.s_obj = parse_number(f[4], "s_obj", where);
      row.s_room = parse_number(f[5], "s_room", where);
      if (!std::ranges::all_of(f.begin() + 8, f.end(), &std::string::empty)) {
        static constexpr std::array<std::string_view, 7> kPoseColumns = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
        std::array<double, 7> v{};
        for (int i = 0; i < 7; ++i) v[i] = parse_number(f[8 + i], kPoseColumns[i], where);
        row.pose = Pose{{v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]}};
      }
    }
    row.room = f[6];
    row.objects = f[7];
    if (fields > kFields) row.map = f[kFields];
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace fmloc
