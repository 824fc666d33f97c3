// The map file (map/map_store.hpp): any bytes as a map someone shares, opened read-only and then
// for writing, each followed by every read. What reads back must be consistent with the map's
// settings: embeddings of embedding_dim values, one cosine per label, features for each frame, a
// map part's shard record in range, patch descriptors of the size their header says.
#include <filesystem>
#include <string>

#include "features/local_features.hpp"
#include "fuzz_support.hpp"
#include "map/map_store.hpp"

namespace {

using namespace fmloc;

void read_everything(MapStore& store) {
  const std::optional<MapSettings> settings = store.settings();
  if (settings && settings->shard) {  // a map part's record: a shard of its count, positions in order
    const MapShard& shard = *settings->shard;
    FUZZ_CHECK(shard.index >= 0 && shard.index < shard.count);
    for (std::size_t i = 0; i < shard.positions.size(); ++i)
      FUZZ_CHECK(shard.positions[i] >= 0 && shard.positions[i] < shard.sequence_frames &&
                 (i == 0 || shard.positions[i] > shard.positions[i - 1]));
  }
  const std::vector<MapLabel> labels = store.labels();
  for (const MapLabel& label : labels) FUZZ_CHECK(settings && label.embedding.size() == std::size_t(settings->embedding_dim));
  const std::vector<StoredFrame> frames = store.frames();
  for (const StoredFrame& frame : frames) {
    if (!frame.description) continue;
    FUZZ_CHECK(settings && frame.description->image_embedding.size() == std::size_t(settings->embedding_dim));
    FUZZ_CHECK(frame.description->cosines.size() == labels.size());
  }
  for (const std::string& extractor : {local_feature_identity({}), std::string("orb-v0")}) {
    const auto features = store.local_features(extractor);
    FUZZ_CHECK(features.size() == frames.size());
  }
  store.netvlad_model();
  const auto netvlad = store.netvlad_descriptors();
  FUZZ_CHECK(netvlad.size() == frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const std::optional<NetVladDescriptors> patches = store.patch_descriptors(static_cast<int>(f), 16);
    if (!patches) continue;
    std::size_t floats = 0;
    for (const int n : patches->patches) floats += static_cast<std::size_t>(n) * 16;
    FUZZ_CHECK(patches->data.size() == floats);
  }
  store.patch_descriptor_bytes();
  for (const MapLabel& label : store.room_labels())
    FUZZ_CHECK(settings && label.embedding.size() == std::size_t(settings->embedding_dim));
  for (const auto& [key, answer] : store.cached_answers()) FUZZ_CHECK(store.cached_answer(key) == answer);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path dir = fuzz::scratch_dir();
  for (const char* stale : {"map.fmloc-journal", "map.fmloc-wal", "map.fmloc-shm"})
    std::filesystem::remove(dir / stale);
  const auto path = fuzz::scratch_file("map.fmloc", fuzz::as_text(data, size));
  fuzz::run([&] {
    MapStore store = MapStore::open(path, MapStore::Mode::ReadOnly);
    read_everything(store);
  });
  return fuzz::run([&] {
    MapStore store = MapStore::open(path, MapStore::Mode::ReadWrite);
    read_everything(store);
  });
}
