// internal.hpp: several maps of one build joined into the one a Localizer ranks.
#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "api/internal.hpp"
#include "map/map_shards.hpp"

namespace fmloc {
namespace {

constexpr std::string_view kNotOneBuild = "several maps: the maps are not of one build";

BuildFields fields_of(const LoadedMap& map) {
  BuildFields fields = build_fields(map.settings, map.labels);
  fields.push_back(netvlad_field(MapStore::open(map.file, MapStore::Mode::ReadOnly).netvlad_model()));
  return fields;
}

}  // namespace

std::string map_name(const Map& map) { return map.file().filename().string(); }

Map join_maps(std::span<const Map> maps) {
  if (maps.empty()) throw Error("no map given");
  if (maps.size() == 1) return maps.front();
  const LoadedMap& first = *MapAccess::impl(maps.front()).loaded;
  const BuildFields expected = fields_of(first);
  auto joined = std::make_shared<LoadedMap>(LoadedMap{first.file, first.settings, first.labels, {}, {}, {}});
  std::set<std::string> names;
  std::map<std::string, MapLabel> room_labels;
  for (const Map& map : maps) {
    const LoadedMap& m = *MapAccess::impl(map).loaded;
    if (&map != &maps.front()) check_same_build(kNotOneBuild, first.file, expected, m.file, fields_of(m));
    if (!names.insert(map_name(map)).second)
      throw Error(fmt::format("several maps: two maps are named {} (results name a match's map by its file name; "
                              "give each map another name)",
                              printable(map_name(map))));
    joined->frames.insert(joined->frames.end(), m.frames.begin(), m.frames.end());
    for (const MapLabel& label : m.room_labels) room_labels.emplace(label.text, label);  // one text, one embedding
    joined->answers.insert(m.answers.begin(), m.answers.end());
  }
  for (auto& [text, label] : room_labels) joined->room_labels.push_back(std::move(label));
  auto impl = std::make_shared<Map::Impl>();
  impl->loaded = std::move(joined);
  impl->simulated = MapAccess::impl(maps.front()).simulated;
  impl->parts.assign(maps.begin(), maps.end());
  return MapAccess::make(std::move(impl));
}

}  // namespace fmloc
