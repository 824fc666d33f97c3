// The global index of a map: fmloc map index, and how localizing chooses between it and exact search.
#include <fmt/format.h>

#include "api/internal.hpp"
#include "io/log.hpp"
#include "io/names.hpp"
#include "localize/global_index.hpp"

namespace fmloc {

std::string_view global_index_kind_name(GlobalIndexKind kind) {
  switch (kind) {
    case GlobalIndexKind::Auto: return "auto";
    case GlobalIndexKind::Exact: return "exact";
    case GlobalIndexKind::Ivf: return "ivf";
  }
  return "?";
}

GlobalIndexKind parse_global_index_kind(std::string_view name) {
  return parse_name(name, {GlobalIndexKind::Auto, GlobalIndexKind::Exact, GlobalIndexKind::Ivf}, global_index_kind_name,
                    "global index");
}

MapIndexSummary index_map(const std::filesystem::path& map_file, const GlobalIndexOptions& options) {
  options.check();
  const LoadedMap map = LoadedMap::load(map_file);
  const IvfIndex index = build_clip_index(map, {.nlist = options.nlist});
  const std::vector<std::byte> bytes = index.serialize();
  MapStore store = MapStore::open(map_file, MapStore::Mode::ReadWrite);
  store.put_derived(kClipIndexKey, bytes);
  store_transitions(store, map.frames);
  return {static_cast<int>(map.frames.size()), index.nlist(), bytes.size()};
}

void index_if_large(const std::filesystem::path& map_file, int frames, const GlobalIndexOptions& options) {
  if (frames < options.exact_below) return;
  // What is there is current: any change of the frames deletes it (a resumed build that wrote nothing).
  {
    MapStore store = MapStore::open(map_file, MapStore::Mode::ReadWrite);
    if (options.kind == GlobalIndexKind::Exact || store.has_derived(kClipIndexKey)) return store_transitions(store);
  }
  index_map(map_file, options);  // the index, and the transitions from the frames it loads once
}

GlobalSearch global_search(const LoadedMap& map, const GlobalIndexOptions& options) {
  const bool large = static_cast<int>(map.frames.size()) >= options.exact_below;
  if (options.kind == GlobalIndexKind::Exact || (options.kind == GlobalIndexKind::Auto && !large)) return {};
  std::optional<IvfIndex> index = stored_clip_index(map);
  if (index) return {std::make_shared<const IvfIndex>(std::move(*index)), options.nprobe};
  if (options.kind == GlobalIndexKind::Ivf)
    throw Error(fmt::format("{}: the map has no global index (run fmloc map index)", map.file.string()));
  log_warning(fmt::format("{}: {} references and no global index: searching every one (fmloc map index builds one)",
                       map.file.string(), map.frames.size()));
  return {};
}

}  // namespace fmloc
