// The leave-one-label-out landmark study on 2,000 references, 500 queries and 100 labels, under
// each landmark rule (intersect, restrict): the naive definition against landmark_study, on one
// thread and on all cores. Before timing, the program checks once per rule that both give the
// same doubles and counts and aborts otherwise.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "landmarks/landmark_study.hpp"

namespace fmloc {
namespace {

constexpr int kReferences = 2'000;
constexpr int kQueries = 500;
constexpr int kLabels = 100;
constexpr int kRooms = 10;
constexpr int kRoomDimension = 512;  // the size of the random room embeddings
constexpr float kClipScale = 100.0f;

struct BenchStudy {
  RoomTable rooms;
  std::vector<StudyFrame> references, queries;
  StudySettings settings{kClipScale, 5, kDefaultRoomThreshold};
};

constexpr LandmarkRule kRules[] = {LandmarkRule::Intersect, LandmarkRule::Restrict};

bool same(const StudyError& a, const StudyError& b) {
  return a.mean_error_m == b.mean_error_m && a.unknown == b.unknown && a.emptied_queries == b.emptied_queries &&
         a.emptied_references == b.emptied_references;
}

bool same(const LandmarkStudy& a, const LandmarkStudy& b) {
  return same(a.baseline, b.baseline) && std::ranges::equal(a.without, b.without, [](const auto& x, const auto& y) {
           return same(x, y);
         });
}

// The study under a rule (state.range(0): its index in kRules).
StudySettings settings_of(const BenchStudy& study, int rule) {
  StudySettings settings = study.settings;
  settings.rule = kRules[rule];
  return settings;
}

// A row of 8 m x 6 m rooms. Every label is an object with one to three instances in random rooms;
// a frame's cosine for a label rises from about 0.17 to 0.33 as the nearest instance in its room
// gets closer, with noise, so that the top-5 names the objects nearby, some of them repeated
// elsewhere. One query in seven carries a wrong room label.
const BenchStudy& bench_study() {
  static const BenchStudy study = [] {
    BenchStudy study;
    std::mt19937 random(2023);
    std::normal_distribution<float> component;
    for (int room = 0; room < kRooms; ++room) {
      std::vector<float> embedding(kRoomDimension);
      for (float& value : embedding) value = component(random);
      study.rooms.add("room " + std::to_string(room), std::move(embedding));
    }
    std::uniform_int_distribution<int> any_room(0, kRooms - 1), instance_count(1, 3);
    std::uniform_real_distribution<double> along(0, 8), across(0, 6);
    struct Instance {
      int room;
      double x, y;
    };
    std::vector<std::vector<Instance>> instances(kLabels);
    for (auto& label_instances : instances)
      for (int i = instance_count(random); i > 0; --i) label_instances.push_back({any_room(random), along(random), across(random)});

    const auto frame = [&](float noise, double wrong_room_chance) {
      const int room = any_room(random);
      const double x = along(random), y = across(random);
      std::normal_distribution<float> jitter(0.0f, noise);
      StudyFrame frame;
      for (const auto& label_instances : instances) {
        double nearest = 1e9;
        for (const Instance& instance : label_instances)
          if (instance.room == room) nearest = std::min(nearest, std::hypot(instance.x - x, instance.y - y));
        const float cosine = 0.17f + 0.16f * static_cast<float>(std::exp(-nearest * nearest / 8)) + jitter(random);
        frame.cosines.push_back(std::clamp(cosine, 0.15f, 0.35f));
      }
      frame.room = std::bernoulli_distribution(wrong_room_chance)(random) ? any_room(random) : room;
      frame.position = {10.0 * room + x, y, 1.2};
      return frame;
    };
    for (int r = 0; r < kReferences; ++r) study.references.push_back(frame(0.012f, 0.0));
    for (int q = 0; q < kQueries; ++q) study.queries.push_back(frame(0.02f, 1.0 / 7));

    for (int rule = 0; rule < 2; ++rule) {
      const StudySettings settings = settings_of(study, rule);
      const std::string name(landmark_rule_name(kRules[rule]));
      const LandmarkStudy naive = landmark_study_naive(study.references, study.queries, study.rooms, settings);
      for (const int threads : {1, 0})
        if (!same(landmark_study(study.references, study.queries, study.rooms, settings, threads), naive)) {
          std::fprintf(stderr, "landmark_bench: landmark_study (%s, threads %d) differs from landmark_study_naive\n",
                       name.c_str(), threads);
          std::abort();
        }
      int changed = 0;
      double largest_gain = -1e9;
      for (const StudyError& error : naive.without) {
        changed += error.mean_error_m != naive.baseline.mean_error_m;
        largest_gain = std::max(largest_gain, error.mean_error_m - naive.baseline.mean_error_m);
      }
      std::fprintf(stderr,
                   "landmark_bench: %s: fast == naive; baseline error %.3f m, %d of %d removals change it, the "
                   "largest gain %.3f m, %zu landmarks\n",
                   name.c_str(), naive.baseline.mean_error_m, changed, kLabels, largest_gain, select_landmarks(naive).size());
    }
    return study;
  }();
  return study;
}

// rule 0: intersect, 1: restrict.
void BM_LandmarkStudyNaive(benchmark::State& state) {
  const BenchStudy& study = bench_study();
  const StudySettings settings = settings_of(study, static_cast<int>(state.range(0)));
  for (auto _ : state)
    benchmark::DoNotOptimize(landmark_study_naive(study.references, study.queries, study.rooms, settings));
}
BENCHMARK(BM_LandmarkStudyNaive)->ArgName("rule")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// threads 0: all cores.
void BM_LandmarkStudyFast(benchmark::State& state) {
  const BenchStudy& study = bench_study();
  const StudySettings settings = settings_of(study, static_cast<int>(state.range(0)));
  const int threads = static_cast<int>(state.range(1));
  for (auto _ : state)
    benchmark::DoNotOptimize(landmark_study(study.references, study.queries, study.rooms, settings, threads));
}
BENCHMARK(BM_LandmarkStudyFast)
    ->ArgNames({"rule", "threads"})
    ->ArgsProduct({{0, 1}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace fmloc
