// fmloc bench clip: times the CLIP engine on a model of a given geometry with random weights,
// written as a model folder and loaded through the normal loader, so it runs the code users run.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include <unistd.h>

#include "cli/commands.hpp"
#include "cli/args.hpp"
#include "cli/bench_support.hpp"
#include "cli/command_options.hpp"
#include "fmloc/clip.hpp"
#include "clip/linear.hpp"
#include "sim/random_model.hpp"
#include "io/data_files.hpp"

namespace fmloc::cli {
namespace {

constexpr const char* kHelp = R"(usage: fmloc bench clip [--threads N] [--batch N] [--profile] [--precision P] [--json] [--runs N]
                        [geometry options]

Writes a CLIP model with random weights (default: ViT-B/32) to a temporary folder, loads it and
prints median timings: ms per image at batch 1, images/s at batch 8 (or --batch N), ms to encode
the 80 COCO prompts "a photo of a {label}.", and GFLOP/s. Without --threads it measures 1 thread
and all cores. With --json it prints one JSON line per thread count. Each also gives the model
load time (load_ms) and the peak resident memory so far (peak_rss_mb).

options:
  --threads N        measure only with N threads
  --batch N          the batch size measured besides batch 1 (default 8)
  --profile          also time every stage (each GEMM shape, attention, layer norms, embeddings,
                     copies) over --runs passes at batch 1, at the --batch size and of the prompts,
                     with GFLOP/s or GB/s per stage
  --precision P      fp32 (default) or bf16 (needs a CPU with avx512_bf16 or AMX)
  --runs N           timed repetitions per case (default 10); the median is reported
  --json             machine-readable output
  --image-size N --patch-size N --vision-width N --vision-layers N --vision-heads N
  --text-width N --text-layers N --text-heads N --embed-dim N   geometry (default ViT-B/32)
  --gelu             exact GELU instead of QuickGELU (LAION's OpenCLIP models)

The matmul kernels are oneDNN's; ONEDNN_MAX_CPU_ISA limits the instruction set they use.
)";

double tower_flops(const TowerGeometry& t, double tokens) {
  const double w = t.width, h = t.mlp_hidden;
  const double per_layer = 2 * tokens * w * 3 * w + 4 * tokens * tokens * w + 2 * tokens * w * w + 4 * tokens * w * h;
  return per_layer * t.layers;
}

double image_flops(const ClipGeometry& g) {
  const double patches = g.grid() * g.grid();
  return 2 * patches * 3 * g.patch_size * g.patch_size * g.vision.width + tower_flops(g.vision, g.image_tokens()) +
         2.0 * g.vision.width * g.embed_dim;
}

template <typename F>
double median_ms(int runs, F&& f) {
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

// Stage timings of runs passes of encode, as a table or as JSON rows.
template <typename F>
nlohmann::json profile_passes(ClipModel& model, int runs, F&& encode) {
  ClipProfile profile;
  model.set_profile(&profile);
  for (int i = 0; i < runs; ++i) encode();
  model.set_profile(nullptr);
  double total = 0;
  for (const auto& s : profile.stages) total += s.seconds;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& s : profile.stages)
    rows.push_back({{"stage", s.name},
                    {"calls_per_pass", static_cast<double>(s.calls) / runs},
                    {"ms_per_pass", s.seconds * 1e3 / runs},
                    {"share", total > 0 ? s.seconds / total : 0.0},
                    {"gflops", s.flops > 0 ? s.flops / s.seconds / 1e9 : 0.0},
                    {"gbytes_per_s", s.bytes > 0 ? s.bytes / s.seconds / 1e9 : 0.0}});
  std::stable_sort(rows.begin(), rows.end(),
                   [](const nlohmann::json& a, const nlohmann::json& b) { return a["ms_per_pass"] > b["ms_per_pass"]; });
  return rows;
}

void print_profile(const std::string& title, const nlohmann::json& rows) {
  double total = 0;
  for (const auto& r : rows) total += r["ms_per_pass"].get<double>();
  std::printf("  profile of %s: %.2f ms per pass\n", title.c_str(), total);
  std::printf("    %-44s %6s %9s %6s %9s %7s\n", "stage", "calls", "ms", "share", "GFLOP/s", "GB/s");
  for (const auto& r : rows) {
    const double gflops = r["gflops"], gbs = r["gbytes_per_s"];
    std::printf("    %-44s %6.0f %9.3f %5.1f%% %9s %7s\n", r["stage"].get<std::string>().c_str(),
                r["calls_per_pass"].get<double>(), r["ms_per_pass"].get<double>(), 100 * r["share"].get<double>(),
                gflops > 0 ? std::to_string(static_cast<int>(gflops + 0.5)).c_str() : "",
                gbs > 0 ? std::to_string(static_cast<int>(gbs + 0.5)).c_str() : "");
  }
}

std::vector<std::string> coco_prompts() {
  std::ifstream in(find_data_file("coco_labels.txt"));
  std::vector<std::string> prompts;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') prompts.push_back("a photo of a " + line + ".");
  return prompts;
}

}  // namespace

std::string bench_clip_help() { return kHelp; }

int run_bench_clip(const std::vector<std::string>& argv) {
  const std::vector<std::string> geometry_options = {"image-size", "patch-size", "vision-width", "vision-layers",
                                                     "vision-heads", "text-width", "text-layers", "text-heads",
                                                     "embed-dim"};
  std::vector<OptionSpec> specs = {{"threads", true}, {"runs", true},  {"batch", true},     {"profile", false},
                                   {"json", false},   {"gelu", false}, {"precision", true}, {"help", false}};
  for (const auto& name : geometry_options) specs.push_back({name, true});
  const Args args("fmloc bench clip", argv, specs);
  if (print_help_if_asked(args, kHelp)) return 0;
  if (!args.positionals().empty()) throw Error("usage: fmloc bench clip [options] (see fmloc bench clip --help)");

  ClipGeometry g = vit_b32_geometry();
  g.image_size = args.positive_int("image-size", g.image_size);
  g.patch_size = args.positive_int("patch-size", g.patch_size);
  g.vision.width = args.positive_int("vision-width", g.vision.width);
  g.vision.layers = args.positive_int("vision-layers", g.vision.layers);
  g.vision.heads = args.positive_int("vision-heads", g.vision.heads);
  g.vision.mlp_hidden = 4 * g.vision.width;
  g.text.width = args.positive_int("text-width", g.text.width);
  g.text.layers = args.positive_int("text-layers", g.text.layers);
  g.text.heads = args.positive_int("text-heads", g.text.heads);
  g.text.mlp_hidden = 4 * g.text.width;
  g.embed_dim = args.positive_int("embed-dim", g.embed_dim);
  if (args.flag("gelu")) g.vision.activation = g.text.activation = Activation::Gelu;
  const int runs = args.positive_int("runs", 10);
  const int batch = args.positive_int("batch", 8);
  if (batch > kMaxClipBatch) throw Error("--batch must be at most " + std::to_string(kMaxClipBatch));
  const bool json = args.flag("json"), profile = args.flag("profile");

  const int all_cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<int> thread_counts = {1, all_cores};
  if (args.last("threads")) thread_counts = {args.positive_int("threads", 1)};
  thread_counts.erase(std::unique(thread_counts.begin(), thread_counts.end()), thread_counts.end());

  TempModelDir dir;
  write_random_clip_model(dir.path, g, 42);
  ClipOptions options;
  apply(args, options, {"precision"});
  options.batch_size = batch;
  const auto load_start = std::chrono::steady_clock::now();
  ClipModel model = ClipModel::load(dir.path, options);
  const double load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start).count();
  const int pixels_per_image = 3 * g.image_size * g.image_size;
  Matrix batch_n(batch, pixels_per_image);
  std::mt19937 rng(7);
  std::normal_distribution<float> normal;
  for (auto& v : batch_n.data) v = normal(rng);
  Matrix batch1(1, pixels_per_image);
  std::copy_n(batch_n.data.begin(), pixels_per_image, batch1.data.begin());
  const std::vector<std::string> prompts = coco_prompts();
  const auto prompt_ids = model.encode_texts(prompts).input_ids;
  const double flops = image_flops(g);

  if (!json)
    std::printf("CLIP image %d/%d, vision width %d x %d layers, text width %d x %d layers; oneDNN kernels for %s; "
                "%s; median of %d runs; model load %.0f ms\n",
                g.image_size, g.patch_size, g.vision.width, g.vision.layers, g.text.width, g.text.layers,
                kernel_isa().c_str(), std::string(precision_name(options.precision)).c_str(), runs, load_ms);
  const std::string batch_key = std::to_string(batch);
  for (int threads : thread_counts) {
    model.set_threads(threads);
    model.encode_pixels(batch_n);  // warm-up: buffers reach their size, threads start
    model.encode_input_ids(prompt_ids);
    const double b1 = median_ms(runs, [&] { model.encode_pixels(batch1); });
    const double bn = median_ms(runs, [&] { model.encode_pixels(batch_n); });
    const double text = median_ms(runs, [&] { model.encode_input_ids(prompt_ids); });
    const double images_per_s = batch * 1000.0 / bn;
    const double gflops_b1 = flops / b1 / 1e6, gflops_bn = flops * batch / bn / 1e6;
    nlohmann::json profiles;
    if (profile) {
      profiles["image_b1"] = profile_passes(model, runs, [&] { model.encode_pixels(batch1); });
      profiles["image_b" + batch_key] = profile_passes(model, runs, [&] { model.encode_pixels(batch_n); });
      profiles["text_80"] = profile_passes(model, runs, [&] { model.encode_input_ids(prompt_ids); });
    }
    if (json) {
      nlohmann::json line = {{"threads", threads},       {"image_ms_b1", b1},         {"batch", batch},
                             {"images_per_s_b" + batch_key, images_per_s},        {"text_ms_80", text},
                             {"gflops_b1", gflops_b1},   {"gflops_b" + batch_key, gflops_bn},
                             {"prompts", prompts.size()}, {"image_gflop", flops / 1e9}, {"kernel_isa", kernel_isa()},
                             {"runs", runs},              {"load_ms", load_ms},       {"peak_rss_mb", peak_rss_mb()},
                             {"precision", precision_name(options.precision)}};
      if (profile) line["profile"] = profiles;
      std::printf("%s\n", line.dump().c_str());
    } else {
      std::printf("threads %d: image batch 1 %.2f ms (%.0f GFLOP/s), batch %d %.1f images/s (%.0f GFLOP/s), "
                  "%zu prompts %.2f ms; peak resident memory %.0f MB\n",
                  threads, b1, gflops_b1, batch, images_per_s, gflops_bn, prompts.size(), text, peak_rss_mb());
      if (profile) {
        print_profile("an image at batch 1", profiles["image_b1"]);
        print_profile("a batch of " + batch_key + " images", profiles["image_b" + batch_key]);
        print_profile(std::to_string(prompts.size()) + " prompts", profiles["text_80"]);
      }
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace fmloc::cli
