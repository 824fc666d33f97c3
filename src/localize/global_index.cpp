#include "localize/global_index.hpp"

#include "descriptor/embedding_math.hpp"

namespace fmloc {

std::vector<std::vector<float>> unit_image_embeddings(const LoadedMap& map) {
  std::vector<std::vector<float>> out;
  out.reserve(map.frames.size());
  for (const StoredFrame& frame : map.frames) out.push_back(unit_vector(frame.description->image_embedding));
  return out;
}

namespace {

int embedding_dim(const LoadedMap& map) { return static_cast<int>(map.frames.front().description->image_embedding.size()); }

}  // namespace

IvfIndex build_clip_index(const LoadedMap& map, const IvfBuildOptions& options) {
  const std::vector<std::vector<float>> unit = unit_image_embeddings(map);
  return IvfIndex::build([&unit](std::int64_t r) { return unit[r].data(); }, static_cast<std::int64_t>(unit.size()),
                         embedding_dim(map), IndexMetric::InnerProduct, options);
}

std::optional<IvfIndex> stored_clip_index(const LoadedMap& map) {
  const std::optional<std::vector<std::byte>> bytes = MapStore::open(map.file, MapStore::Mode::ReadOnly).derived(kClipIndexKey);
  if (!bytes) return std::nullopt;
  return IvfIndex::parse(*bytes, static_cast<std::int64_t>(map.frames.size()), embedding_dim(map),
                         IndexMetric::InnerProduct, map.file.string());
}

}  // namespace fmloc
