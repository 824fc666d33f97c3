#include "filter/map_connections.hpp"

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "io/csv.hpp"

namespace fmloc {
namespace {

constexpr std::string_view kHeader = "map_a,frame_a,map_b,frame_b";
constexpr const char* kColumns[] = {"map_a", "frame_a", "map_b", "frame_b"};

}  // namespace

std::vector<MapConnection> parse_map_connections(std::string_view text, const std::filesystem::path& file) {
  const std::vector<Record> records = parse_csv(text, file);
  if (records.empty() || fmt::format("{}", fmt::join(records.front().fields, ",")) != kHeader)
    Location{file, records.empty() ? 1 : records.front().line}.fail(fmt::format("expected the header {}", kHeader));
  std::vector<MapConnection> out;
  for (std::size_t r = 1; r < records.size(); ++r) {
    const Location where{file, records[r].line};
    const std::vector<std::string>& f = records[r].fields;
    if (f.size() != 4) where.fail(fmt::format("{} fields, expected 4 ({})", f.size(), kHeader));
    for (std::size_t i = 0; i < f.size(); ++i)
      if (f[i].empty()) where.fail(fmt::format("{} is empty", kColumns[i]));
    out.push_back({f[0], f[1], f[2], f[3], records[r].line});
  }
  return out;
}

std::vector<MapConnection> read_map_connections(const std::filesystem::path& file) {
  return parse_map_connections(read_file(file), file);
}

}  // namespace fmloc
