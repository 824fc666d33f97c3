// fmloc align's pairs file (its own file: the fuzz target builds it without the alignment).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <span>

#include "fmloc/align.hpp"
#include "fmloc/core.hpp"
#include "io/csv.hpp"

namespace fmloc {
namespace {

constexpr std::array<std::string_view, 7> kPoseColumns = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
constexpr double kMaxQuaternionNormError = 1e-3;

}  // namespace

std::vector<AlignPair> read_align_pairs(const std::filesystem::path& file) {
  const std::vector<Record> records = parse_csv(read_file(file), file);
  if (records.empty()) throw Error(file.string() + ": empty (expected the header query,reference[,tx,ty,tz,qx,qy,qz,qw])");
  const std::vector<std::string>& header = records.front().fields;
  const auto column = [&](std::string_view name) -> std::optional<std::size_t> {
    const auto it = std::ranges::find(header, name);
    return it == header.end() ? std::nullopt : std::optional(static_cast<std::size_t>(it - header.begin()));
  };
  const auto query = column("query"), reference = column("reference");
  if (!query || !reference) throw Error(file.string() + ":1: the header must name the columns query and reference");
  std::array<std::optional<std::size_t>, 7> pose;
  for (std::size_t k = 0; k < pose.size(); ++k) pose[k] = column(kPoseColumns[k]);
  const bool with_pose = std::ranges::all_of(pose, [](const auto& c) { return c.has_value(); });
  if (!with_pose && std::ranges::any_of(pose, [](const auto& c) { return c.has_value(); }))
    throw Error(file.string() + ":1: the relative pose needs all of tx, ty, tz, qx, qy, qz, qw");
  std::vector<AlignPair> pairs;
  for (const Record& record : std::span(records).subspan(1)) {
    const Location where{file, record.line};
    if (record.fields.size() != header.size())
      where.fail(fmt::format("{} fields, the header has {}", record.fields.size(), header.size()));
    AlignPair pair{record.fields[*query], record.fields[*reference], std::nullopt};
    if (with_pose) {
      std::array<double, 7> v;
      for (std::size_t k = 0; k < v.size(); ++k) v[k] = parse_number(record.fields[*pose[k]], kPoseColumns[k], where);
      const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
      if (!(std::abs(norm - 1) <= kMaxQuaternionNormError))
        where.fail(fmt::format("quaternion (qx, qy, qz, qw) has norm {}, not 1", norm));
      pair.relative = Pose{{v[0], v[1], v[2]}, {v[3] / norm, v[4] / norm, v[5] / norm, v[6] / norm}};
    }
    pairs.push_back(std::move(pair));
  }
  if (pairs.empty()) throw Error(file.string() + ": lists no pairs");
  return pairs;
}

}  // namespace fmloc
