// Opening a map with and without patch descriptors (map build --netvlad): the same 20 frames
// (512-dimensional embeddings, 112 labels), once without NetVLAD and once with the performance
// preset's descriptors, 4096 x (1131 + 936 + 759) float32 per frame, 46 MB each (0.9 GB in all).
// Map::open reads settings, labels, frames and descriptions and checks the file's integrity; the
// patch descriptors are neither loaded nor checked, so both should open alike.
// FMLOC_BENCH_DIR: where the two maps are written (default: the system's temp folder).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <random>

#include "fmloc/fmloc.hpp"
#include "map/map_store.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
constexpr int kFrames = 20, kDim = 512, kLabels = 112, kPcs = 4096;

std::vector<float> values(std::size_t n, std::mt19937& random) {
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> v(n);
  for (float& x : v) x = u(random);
  return v;
}

fs::path make_map(const std::string& name, bool patches) {
  const char* dir = std::getenv("FMLOC_BENCH_DIR");
  const fs::path file = (dir ? fs::path(dir) : fs::temp_directory_path()) / name;
  fs::remove(file);
  std::mt19937 random(1);
  MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
  MapSettings settings;
  settings.encoder_identity = "bench";
  settings.model_source = "bench";
  settings.logit_scale_exp = 100;
  settings.embedding_dim = kDim;
  std::vector<MapLabel> labels;
  for (int l = 0; l < kLabels; ++l) labels.push_back({"label " + std::to_string(l), values(kDim, random)});
  store.reset(settings, labels);
  std::vector<MapFrame> frames;
  std::vector<std::pair<int, FrameDescription>> descriptions;
  for (int f = 0; f < kFrames; ++f) {
    frames.push_back({std::to_string(f) + ".png", "/data/" + std::to_string(f) + ".png", std::string(64, 'a'),
                      Pose{{1.0 * f, 0, 0}, {0, 0, 0, 1}}, "office"});
    descriptions.push_back({f, {values(kDim, random), values(kLabels, random), "office", {"office"}}});
  }
  store.sync_frames(frames);
  store.put_descriptions(descriptions);
  if (patches) {
    const NetVladModel model{"patchnetvlad sha256:bench", "/models/bench.pth.tar", "performance", "{}"};
    for (int f = 0; f < kFrames; ++f) {
      const std::pair<int, NetVladDescriptors> row{
          f, {values(kPcs, random), {1131, 936, 759}, values(std::size_t{kPcs} * (1131 + 936 + 759), random)}};
      store.put_netvlad(model, std::span(&row, 1));
    }
  }
  return file;
}

// Both maps, written once for every repetition and removed at exit.
struct Maps {
  fs::path plain = make_map("bench_plain.fmloc", false), patches = make_map("bench_patches.fmloc", true);
  ~Maps() {
    fs::remove(plain);
    fs::remove(patches);
  }
};

void open_map(benchmark::State& state, bool patches) {
  static const Maps maps;
  const fs::path& file = patches ? maps.patches : maps.plain;
  for (auto _ : state) benchmark::DoNotOptimize(Map::open(file).size());
  state.counters["MB"] = static_cast<double>(fs::file_size(file)) / 1e6;
}

void BM_OpenMap_WithoutPatchDescriptors(benchmark::State& state) { open_map(state, false); }
BENCHMARK(BM_OpenMap_WithoutPatchDescriptors)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly();
void BM_OpenMap_WithPatchDescriptors(benchmark::State& state) { open_map(state, true); }
BENCHMARK(BM_OpenMap_WithPatchDescriptors)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly();

}  // namespace
}  // namespace fmloc
