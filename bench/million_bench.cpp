// A map of a million frames (issue 28): writes a synthetic map of N frames, then measures in a
// fresh process (so that its peak RSS is the open's alone) Map::open, semantic matching and exact
// clip-global retrieval, and prints a table.
//
// The frames are a random walk over many copies of the simulated office floor (one floor every
// 10,000 frames, 4 m apart), seen by the simulated sensor (sim/vision_language_sensor.hpp) with
// the default object labels; random unit vectors stand in for the 512-d image embeddings. No ORB
// keypoints. The frames and their descriptions go straight through MapStore, 50,000 to a
// transaction: map build's sequence reading and encoder add nothing to what is measured here.
//
//   million_bench [--frames N] [--queries Q] [--dir DIR] [--keep]
// FMLOC_BENCH_FRAMES: N when --frames is not given (default 1,000,000); FMLOC_BENCH_DIR: DIR
// (default: the system's temp folder). --keep leaves the map file there.
#include <fmt/format.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "api/internal.hpp"
#include "descriptor/embedding_math.hpp"
#include "fmloc/fmloc.hpp"
#include "localize/map_matcher.hpp"
#include "map/map_builder.hpp"
#include "map/map_store.hpp"
#include "sim/vision_language_sensor.hpp"

extern char** environ;

namespace fmloc {
namespace {

namespace fs = std::filesystem;
constexpr int kDim = 512, kFramesPerFloor = 10000, kChunk = 50000;
constexpr double kFloorHeight = 4;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// User and system time of this process: on a machine shared with other work, what wall time is not.
double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + t.tv_usec / 1e6; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

std::vector<float> random_unit(std::mt19937& random) {
  std::normal_distribution<float> component;
  std::vector<float> v(kDim);
  for (float& x : v) x = component(random);
  return unit_vector(v);
}

// The sensor's view of the floor, scored over the default labels: a label that is nowhere on the
// floor gets the cosine of a text naming nothing in view.
struct Sensor {
  SyntheticWorld world = SyntheticWorld::office_floor();
  SimulatedVisionLanguageSensor sensor{world};
  std::vector<std::string> labels = default_object_labels();
  std::vector<int> world_label;  // per label, its index in the sensor's labels, -1 for none

  Sensor() {
    for (const std::string& label : labels) {
      const auto it = std::ranges::find(sensor.labels(), label);
      world_label.push_back(it == sensor.labels().end() ? -1 : static_cast<int>(it - sensor.labels().begin()));
    }
  }
  std::vector<float> cosines(const SimFrame& frame, bool query_run) const {
    const std::vector<float> seen = sensor.cosines(frame, query_run);
    std::vector<float> out(labels.size());
    for (std::size_t l = 0; l < labels.size(); ++l)
      out[l] = world_label[l] >= 0 ? seen[world_label[l]] : sensor.unseen_cosine(frame, query_run, labels[l]);
    return out;
  }
  FrameDescription describe(const SimFrame& frame, bool query_run, std::mt19937& random) const {
    return {random_unit(random), cosines(frame, query_run), frame.room, {frame.room}};
  }
};

// A walk of 0.4 m steps that turns a little at each and turns away from walls and the floor's edge.
class Walk {
 public:
  Walk(const SyntheticWorld& world, std::uint64_t seed) : world_(world), random_(seed) { restart(); }
  SimFrame next(const std::string& name) {
    std::normal_distribution<double> turn(0, 0.3);
    for (int attempt = 0;; ++attempt) {
      const double yaw = yaw_ + turn(random_) + (attempt > 0 ? std::numbers::pi / 2 : 0);
      const double x = x_ + 0.4 * std::cos(yaw), y = y_ + 0.4 * std::sin(yaw);
      if (!world_.room_at(x, y).empty() && world_.line_of_sight({x_, y_}, {x, y})) {
        x_ = x, y_ = y, yaw_ = yaw;
        break;
      }
      if (attempt == 8) restart();
    }
    return {name, {x_, y_, SyntheticWorld::camera_height}, yaw_quaternion(yaw_), world_.room_at(x_, y_)};
  }

 private:
  void restart() {  // at a random frame of the floor's own reference run
    const std::vector<SimFrame>& run = world_.reference_run();
    const SimFrame& start = run[std::uniform_int_distribution<std::size_t>(0, run.size() - 1)(random_)];
    x_ = start.t[0], y_ = start.t[1], yaw_ = frame_yaw(start);
  }
  const SyntheticWorld& world_;
  std::mt19937_64 random_;
  double x_ = 0, y_ = 0, yaw_ = 0;
};

void write_map(const fs::path& file, int frames) {
  const Sensor sensor;
  fs::remove(file);
  MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
  std::mt19937 random(1);
  MapSettings settings;
  settings.encoder_identity = "million_bench";
  settings.model_source = "million_bench";
  settings.logit_scale_exp = sensor.sensor.logit_scale_exp();
  settings.embedding_dim = kDim;
  settings.prompt_template = "a photo of a {}";
  settings.room_embedding_source = kClipRoomEmbeddings;
  std::vector<MapLabel> labels;
  for (const std::string& label : sensor.labels) labels.push_back({label, random_unit(random)});
  store.reset(settings, labels);
  std::vector<MapLabel> rooms;
  for (const Room& room : sensor.world.rooms()) rooms.push_back({room.name, random_unit(random)});
  store.put_room_labels(rooms);

  std::vector<MapFrame> stored;
  stored.reserve(frames);
  std::vector<SimFrame> walked;
  walked.reserve(frames);
  for (int floor = 0; floor * kFramesPerFloor < frames; ++floor) {
    Walk walk(sensor.world, floor);
    for (int i = 0; i < kFramesPerFloor && floor * kFramesPerFloor + i < frames; ++i) {
      SimFrame frame = walk.next(fmt::format("floor{:03}/{:05}.png", floor, i));
      stored.push_back({frame.name, "/bench/" + frame.name, std::string(64, '0'),
                        Pose{{frame.t[0], frame.t[1], frame.t[2] + floor * kFloorHeight}, frame.q}, frame.room});
      walked.push_back(std::move(frame));
    }
  }
  store.sync_frames(stored);
  std::vector<std::pair<int, FrameDescription>> chunk;
  for (int f = 0; f < frames; ++f) {
    chunk.emplace_back(f, sensor.describe(walked[f], false, random));
    if (chunk.size() == kChunk || f + 1 == frames) {
      store.put_descriptions(chunk);
      chunk.clear();
    }
  }
}

struct Row {
  std::string what;
  double value;
  std::string unit, note;
};

void print_rows(const std::vector<Row>& rows) {
  for (const Row& r : rows) fmt::print("{:<34} {:>10.3f} {:<4} {}\n", r.what, r.value, r.unit, r.note);
  std::fflush(stdout);
}

double median(std::vector<double> values) {
  std::ranges::sort(values);
  return values[values.size() / 2];
}

// Runs in a process of its own: Map::open's peak RSS is then its own.
int measure(const fs::path& file, int queries) {
  const double cpu_start = cpu_seconds();
  const auto start = std::chrono::steady_clock::now();
  const Map map = Map::open(file);
  const double open_s = seconds_since(start), open_cpu = cpu_seconds() - cpu_start, open_rss = peak_rss_mb();
  const LoadedMap& loaded = *MapAccess::impl(map).loaded;
  const double stored_mb =
      static_cast<double>(map.size()) * (loaded.settings.embedding_dim + loaded.labels.size()) * 4 / 1e6;
  print_rows({{"Map::open", open_s, "s", fmt::format("{} frames", map.size())},
              {"  CPU time of the open", open_cpu, "s", "user + system"},
              {"  peak RSS after open", open_rss, "MB", fmt::format("{:.2f}x the stored embeddings and scores ({:.0f} MB)",
                                                                     open_rss / stored_mb, stored_mb)}});

  std::unordered_map<std::string, std::vector<float>> room_embeddings;
  for (const MapLabel& room : loaded.room_labels) room_embeddings[room.text] = unit_vector(room.embedding);
  const auto matcher_start = std::chrono::steady_clock::now();
  MatchOptions options;
  options.top_k = loaded.settings.top_k;
  options.theta = loaded.settings.theta;
  const MapMatcher matcher(loaded, options, [&](const std::string& room) { return room_embeddings.at(room); });
  const double matcher_s = seconds_since(matcher_start);

  const Sensor sensor;
  std::mt19937 random(2);
  std::vector<double> semantic, global;
  const std::vector<SimFrame>& run = sensor.world.query_run();
  for (int q = 0; q < queries; ++q) {
    const FrameDescription query = sensor.describe(run[q % run.size()], true, random);
    const std::vector<float>& room = room_embeddings.at(query.room);
    auto t = std::chrono::steady_clock::now();
    const std::vector<Match> matches = matcher.localize(query, room);
    semantic.push_back(seconds_since(t) * 1e3);
    t = std::chrono::steady_clock::now();
    const auto top = matcher.global_top(query, 10);
    global.push_back(seconds_since(t) * 1e3);
    if (matches.empty() || top.size() != 10) throw Error("a query found no reference");
  }
  print_rows({{"MapMatcher (semantic index)", matcher_s, "s", ""},
              {"  peak RSS with the matcher", peak_rss_mb(), "MB", ""},
              {"semantic matching per query", median(semantic), "ms", fmt::format("median of {}, one thread", queries)},
              {"clip-global top 10 per query", median(global), "ms", fmt::format("median of {}, exact", queries)}});
  return 0;
}

int run(int argc, char** argv) {
  const char* env = std::getenv("FMLOC_BENCH_FRAMES");
  int frames = env ? std::atoi(env) : 1'000'000, queries = 100;
  const char* dir_env = std::getenv("FMLOC_BENCH_DIR");
  fs::path dir = dir_env ? fs::path(dir_env) : fs::temp_directory_path(), measured;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--frames" && has_value) frames = std::atoi(argv[++i]);
    else if (arg == "--queries" && has_value) queries = std::atoi(argv[++i]);
    else if (arg == "--dir" && has_value) dir = argv[++i];
    else if (arg == "--measure" && has_value) measured = argv[++i];
    else if (arg == "--keep") keep = true;
    else throw Error(fmt::format("usage: million_bench [--frames N] [--queries Q] [--dir DIR] [--keep] (not '{}')", arg));
  }
  if (frames < 1 || queries < 1) throw Error("--frames and --queries must be positive");
  if (!measured.empty()) return measure(measured, queries);

  const fs::path file = dir / fmt::format("million_bench_{}.fmloc", frames);
  const auto start = std::chrono::steady_clock::now();
  write_map(file, frames);
  print_rows({{"write the map", seconds_since(start), "s",
               fmt::format("{} frames, {:.0f} MB", frames, static_cast<double>(fs::file_size(file)) / 1e6)}});
  const std::string self = fs::read_symlink("/proc/self/exe").string(), q = std::to_string(queries);
  const std::string path = file.string();
  std::vector<char*> child = {const_cast<char*>(self.c_str()), const_cast<char*>("--measure"),
                              const_cast<char*>(path.c_str()), const_cast<char*>("--queries"),
                              const_cast<char*>(q.c_str()), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, self.c_str(), nullptr, nullptr, child.data(), environ) != 0)
    throw Error("cannot start the measuring process");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!keep) fs::remove(file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

}  // namespace
}  // namespace fmloc

int main(int argc, char** argv) {
  try {
    return fmloc::run(argc, argv);
  } catch (const std::exception& e) {
    fmt::print(stderr, "million_bench: {}\n", e.what());
    return 1;
  }
}
