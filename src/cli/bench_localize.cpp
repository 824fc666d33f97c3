// fmloc bench localize: what a robot waits for per camera frame. Builds a map with a CLIP model
// (random ViT-B/32 weights, or --model), grows it to --references references, and times
// Localizer::localize on one in-memory frame against the batch-1 encode of the same frame by the
// same model, in alternating rounds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "cli/args.hpp"
#include "cli/bench_support.hpp"
#include "cli/command_options.hpp"
#include "clip/linear.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/core.hpp"
#include "map/map_store.hpp"
#include "report/thumbnail.hpp"
#include "sim/random_model.hpp"

namespace fmloc::cli {
namespace {

constexpr const char* kHelp = R"(usage: fmloc bench localize [--model DIR] [--references N] [--threads N] [--runs N] [--json]

Builds a map of 4 generated 640x480 frames with the model (default: ViT-B/32 with random weights,
written to a temporary folder), grows it to N references (default 10000) by copying their
descriptions with random perturbations, and times, in alternating rounds, Localizer::localize of
one in-memory frame (semantic matching) against the batch-1 encode of the same frame by the same
model: ClipModel::encode_images (decode and preprocessing included) and encode_pixels (the
network alone, as fmloc bench clip times it). Prints the medians, the medians of the per-round
ratios, the Localizer's start-up time and the peak resident memory.

options:
  --model DIR        a CLIP model folder (Hugging Face or OpenCLIP layout)
  --references N     references in the map (default 10000)
  --threads N        threads of the encoder (default: all cores)
  --runs N           rounds (default 20); medians are reported
  --json             one machine-readable JSON line
)";

constexpr int kWidth = 640, kHeight = 480, kBuiltFrames = 4;

// A frame of smooth random colour gradients with some noise, so that it encodes like a photograph.
Image random_frame(std::mt19937& rng) {
  std::uniform_real_distribution<float> slope(-0.4f, 0.4f), base(40.0f, 200.0f);
  std::normal_distribution<float> noise(0.0f, 6.0f);
  Image image{kWidth, kHeight, ColorMode::RGB, std::vector<std::uint8_t>(3 * kWidth * kHeight), {}};
  for (int c = 0; c < 3; ++c) {
    const float sx = slope(rng), sy = slope(rng), b = base(rng);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x)
        image.pixels[3 * (y * kWidth + x) + c] =
            static_cast<std::uint8_t>(std::clamp(b + sx * x + sy * y + noise(rng), 0.0f, 255.0f));
  }
  return image;
}

// Every reference i gets the description of built frame i % built, its image embedding and cosines
// perturbed, so that matching meets distinct references as in a real map.
void grow_map(const std::filesystem::path& map_file, int references, std::mt19937& rng) {
  MapStore store = MapStore::open(map_file, MapStore::Mode::ReadWrite);
  const std::vector<StoredFrame> built = store.frames();
  std::vector<MapFrame> frames;
  for (int i = 0; i < references; ++i) {
    MapFrame frame = built[i % built.size()].frame;
    frame.name = "reference-" + std::to_string(i);
    frame.pose = Pose{{0.1 * i, 0.0, 0.0}, {0.0, 0.0, 0.0, 1.0}};
    frames.push_back(std::move(frame));
  }
  store.sync_frames(frames);
  std::normal_distribution<float> embedding_noise(0.0f, 0.05f), cosine_noise(0.0f, 0.01f);
  std::vector<std::pair<int, FrameDescription>> descriptions;
  for (int i = 0; i < references; ++i) {
    FrameDescription d = *built[i % built.size()].description;
    double norm = 0;
    for (float& v : d.image_embedding) norm += (v += embedding_noise(rng)) * v;
    for (float& v : d.image_embedding) v = static_cast<float>(v / std::sqrt(norm));
    for (float& c : d.cosines) c += cosine_noise(rng);
    descriptions.emplace_back(i, std::move(d));
  }
  store.put_descriptions(descriptions);
}

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

template <typename F>
double time_ms(F&& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return ms_since(start);
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

}  // namespace

std::string bench_localize_help() { return kHelp; }

int run_bench_localize(const std::vector<std::string>& argv) {
  const Args args("fmloc bench localize", argv,
                  {{"model", true}, {"references", true}, {"threads", true}, {"runs", true}, {"json", false}, {"help", false}});
  if (print_help_if_asked(args, kHelp)) return 0;
  if (!args.positionals().empty()) throw Error("usage: fmloc bench localize [options] (see fmloc bench localize --help)");
  const int references = args.positive_int("references", 10000);
  const int threads = args.last("threads") ? args.positive_int("threads", 1)
                                           : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int runs = args.positive_int("runs", 20);
  const bool json = args.flag("json");

  TempModelDir dir;
  std::filesystem::path model_dir = dir.path / "model";
  if (const auto model = args.last("model")) model_dir = *model;
  else write_random_clip_model(model_dir, vit_b32_geometry(), 42);

  std::mt19937 rng(11);
  const std::filesystem::path sequence = dir.path / "sequence", map_file = dir.path / "map.fmloc";
  std::filesystem::create_directories(sequence);
  for (int i = 0; i < kBuiltFrames; ++i)
    write_file_atomic(sequence / ("frame-" + std::to_string(i) + ".jpg"), make_thumbnail(random_frame(rng), kHeight).jpeg);
  MapBuildOptions build;
  build.model = model_dir.string();
  build.local_features = false;
  build.engine.threads = threads;
  build_map(sequence, map_file, build);
  grow_map(map_file, references, rng);

  const Image query = random_frame(rng);
  const ImageInput frame(ImageView{query.pixels.data(), kWidth, kHeight, 0, PixelFormat::RGB8}, "query");
  LocalizerOptions options;
  options.engine.threads = threads;
  const auto start = std::chrono::steady_clock::now();
  const Localizer localizer(Map::open(map_file), options);
  const double localizer_ms = ms_since(start);
  ClipModel model = ClipModel::load(model_dir, {.threads = threads});
  const int pixels = 3 * model.geometry().image_size * model.geometry().image_size;
  Matrix preprocessed(1, pixels);
  model.preprocess(frame, preprocessed.data.data());

  const auto localize = [&] { localizer.localize(frame); };
  const auto encode = [&] { model.encode_images(std::span(&frame, 1)); };
  const auto network = [&] { model.encode_pixels(preprocessed); };
  for (int i = 0; i < 3; ++i) localize(), encode(), network();  // warm-up: buffers reach their size
  std::vector<double> localize_ms, encode_ms, network_ms, over_encode, over_network;
  for (int round = 0; round < runs; ++round) {
    // Alternating order, so that neither side always runs on the caches the other left.
    double l, e, n;
    if (round % 2 == 0) l = time_ms(localize), e = time_ms(encode), n = time_ms(network);
    else n = time_ms(network), e = time_ms(encode), l = time_ms(localize);
    localize_ms.push_back(l), encode_ms.push_back(e), network_ms.push_back(n);
    over_encode.push_back(l / e), over_network.push_back(l / n);
  }
  if (json) {
    const nlohmann::json line = {{"references", references},
                                 {"threads", threads},
                                 {"localize_ms", median(localize_ms)},
                                 {"encode_ms", median(encode_ms)},
                                 {"encode_pixels_ms", median(network_ms)},
                                 {"localize_over_encode", median(over_encode)},
                                 {"localize_over_encode_pixels", median(over_network)},
                                 {"localizer_ms", localizer_ms},
                                 {"peak_rss_mb", peak_rss_mb()},
                                 {"kernel_isa", kernel_isa()},
                                 {"runs", runs}};
    std::printf("%s\n", line.dump().c_str());
  } else {
    std::printf("localize one 640x480 frame against %d references, %d threads, oneDNN kernels for %s; median of %d rounds\n"
                "  localize %.2f ms; encode of the frame %.2f ms, of its preprocessed pixels %.2f ms\n"
                "  localize / encode %.3f, localize / encode of the pixels %.3f\n"
                "  Localizer start-up (map and model) %.0f ms; peak resident memory %.0f MB (two models)\n",
                references, threads, kernel_isa().c_str(), runs, median(localize_ms), median(encode_ms),
                median(network_ms), median(over_encode), median(over_network), localizer_ms, peak_rss_mb());
  }
  return 0;
}

}  // namespace fmloc::cli
