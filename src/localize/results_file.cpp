#include "localize/results_file.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <charconv>

#include "fmloc/error.hpp"
#include "io/csv.hpp"
#include "io/file_io.hpp"

namespace fmloc {
namespace {

constexpr std::string_view kHeader = "query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw";
constexpr std::size_t kFields = 15;

}  // namespace

std::string objects_field(std::span<const ObjectScore> objects, std::span<const std::string> labels) {
  std::string out;
  for (const ObjectScore& o : objects) out += fmt::format("{}{}:{}", out.empty() ? "" : ";", labels[o.label], o.score);
  return out;
}

void write_results_csv(const std::filesystem::path& file, std::span<const ResultRow> rows) {
  std::string out = std::string(kHeader) + '\n';
  for (const ResultRow& row : rows) {
    out += fmt::format("{},{},{},", csv_field(row.query), row.rank, csv_field(row.reference.value_or(std::string(kUnknownReference))));
    out += row.reference ? fmt::format("{},{},{},", row.score.total, row.score.object, row.score.room) : ",,,";
    out += fmt::format("{},{},", csv_field(row.room), csv_field(row.objects));
    if (row.pose)
      out += fmt::format("{},{},{},{},{},{},{}\n", row.pose->t[0], row.pose->t[1], row.pose->t[2], row.pose->q[0],
                         row.pose->q[1], row.pose->q[2], row.pose->q[3]);
    else
      out += ",,,,,,\n";
  }
  write_file_atomic(file, out);
}

std::vector<ResultRow> read_results_csv(const std::filesystem::path& file) {
  const std::vector<Record> records = parse_csv(read_file(file), file);
  if (records.empty() || fmt::format("{}", fmt::join(records.front().fields, ",")) != kHeader)
    throw Error(fmt::format("{}: not a results file (expected the header {})", file.string(), kHeader));
  std::vector<ResultRow> rows;
  for (std::size_t r = 1; r < records.size(); ++r) {
    const Record& record = records[r];
    const Location where{file, record.line};
    const std::vector<std::string>& f = record.fields;
    if (f.size() != kFields) where.fail(fmt::format("{} fields, expected {}", f.size(), kFields));
    ResultRow row;
    row.query = f[0];
    const auto [end, ec] = std::from_chars(f[1].data(), f[1].data() + f[1].size(), row.rank);
    if (ec != std::errc() || end != f[1].data() + f[1].size() || row.rank < 1)
      where.fail(fmt::format("rank {} is not a positive integer", as_quoted(f[1])));
    if (f[2] != kUnknownReference) {
      row.reference = f[2];
      row.score = {parse_number(f[3], "score", where), parse_number(f[4], "s_obj", where),
                   parse_number(f[5], "s_room", where)};
      if (!std::ranges::all_of(f.begin() + 8, f.end(), &std::string::empty)) {
        static constexpr std::array<std::string_view, 7> kPoseColumns = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
        std::array<double, 7> v{};
        for (int i = 0; i < 7; ++i) v[i] = parse_number(f[8 + i], kPoseColumns[i], where);
        row.pose = Pose{{v[0], v[1], v[2]}, {v[3], v[4], v[5], v[6]}};
      }
    }
    row.room = f[6];
    row.objects = f[7];
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace fmloc
