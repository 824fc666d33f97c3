#pragma once
// Where two maps join (fmloc localize --map-connections, docs/formats.md): a CSV file with the
// header map_a,frame_a,map_b,frame_b and a row per joined pair of reference frames, maps named by
// their file names. The sequence filter gives each pair a transition.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

struct MapConnection {
  std::string map_a, frame_a, map_b, frame_b;
  int line = 0;  // of the file, for messages
};

// Throws fmloc::Error naming the file and line for a wrong header, field count or an empty field.
std::vector<MapConnection> parse_map_connections(std::string_view text, const std::filesystem::path& file);
std::vector<MapConnection> read_map_connections(const std::filesystem::path& file);

}  // namespace fmloc
