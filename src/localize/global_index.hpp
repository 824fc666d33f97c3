#pragma once
// The map's stored index of its references' image embeddings (index/ivf_index.hpp) for the
// clip-global ranking and the local and joint candidates: built by fmloc map index (and map build
// and merge over the exact-search threshold), kept as the map's derived data, which any change
// of the frames deletes.
#include <memory>
#include <optional>
#include <vector>

#include "index/ivf_index.hpp"
#include "localize/map_matcher.hpp"

namespace fmloc {

// The key of the stored index (MapStore::derived).
inline constexpr const char* kClipIndexKey = "global-index/clip-image/ivf";

// The references' unit image embeddings, in frame order.
std::vector<std::vector<float>> unit_image_embeddings(const LoadedMap& map);

// An index over the map's unit image embeddings, by inner product.
IvfIndex build_clip_index(const LoadedMap& map, const IvfBuildOptions& options);

// The index the map file stores; nullopt where it stores none. A stored index that is not one
// for this map is an fmloc::Error naming the file.
std::optional<IvfIndex> stored_clip_index(const LoadedMap& map);

}  // namespace fmloc
