// Sequence filtering on the synthetic office floor (issue 16), through the public API as fmloc
// localize --filter and eval --compare --filter run it: every mode with and without the filter on
// the reported sensor seeds, and re-localization after the robot is carried to another room.
// The temperatures and the motion scale were chosen on sensor seeds 101-105, not on these.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "fmloc/evaluation.hpp"
#include "sim/synthetic.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

constexpr std::uint64_t kReportedSeeds[] = {11, 1, 2, 3, 4};  // 11: kSyntheticModel's, the demo's
// The query run moves 1.36 m per frame on average (0.3 to 2.6 m): the demo's --filter-motion.
constexpr double kMotion = 1.5;

struct SeedResults {
  std::map<std::string, RoomRow> totals;  // by method name ("semantic", "semantic+hmm", ...)
};

// One map per sensor seed, the query run compared with and without the filters.
const std::map<std::uint64_t, SeedResults>& results() {
  static const std::map<std::uint64_t, SeedResults> all = [] {
    std::map<std::uint64_t, SeedResults> out;
    const test::TempDir dir;
    const SyntheticSequences world = write_synthetic_world(dir.path());
    const Sequence queries = read_sequence(world.query, {.require_image_files = false});
    for (const std::uint64_t seed : kReportedSeeds) {
      const std::filesystem::path map_file = dir / ("map" + std::to_string(seed) + ".sqlite");
      build_map(world.reference, map_file, {.model = synthetic_model(seed), .labels = world.labels});
      const Map map = Map::open(map_file);
      const Localizer localizer(map);
      for (const auto& [name, result] :
           compare_modes(localizer, queries,
                         {.filters = {SequenceFilter::Hmm, SequenceFilter::HmmSmooth}, .filter_motion_m = kMotion}))
        out[seed].totals[name] = result.total;
    }
    return out;
  }();
  return all;
}

TEST(SyntheticFilter, NoFilterLowersTheRoomDetectionOnAnySeed) {
  std::printf("[filter] mean / median error [m], room detection [%%] per sensor seed\n");
  for (const auto& [seed, r] : results()) {
    std::printf("  seed %llu:", static_cast<unsigned long long>(seed));
    for (const auto& [name, row] : r.totals)
      std::printf(" %s %.2f/%.2f/%.0f", name.c_str(), row.mean_error_m, row.median_error_m, row.room_detection_pct);
    std::printf("\n");
  }
  // What the table shows: the filters never lower a mode's room detection, on any seed.
  for (const auto& [seed, r] : results())
    for (const char* mode : {"semantic", "local", "joint", "clip-global"})
      for (const char* filter : {"+hmm", "+hmm-smooth"})
        EXPECT_GE(r.totals.at(std::string(mode) + filter).room_detection_pct, r.totals.at(mode).room_detection_pct)
            << "seed " << seed << " " << mode << filter;
}

// The target: the online filter lowers the semantic mean error by at least 30 %, smoothing
// lowers it further, on the demo's seed.
TEST(SyntheticFilter, TheFilterLowersTheSemanticMeanError) {
  const auto& r = results().at(11).totals;
  const double single = r.at("semantic").mean_error_m, online = r.at("semantic+hmm").mean_error_m,
               smoothed = r.at("semantic+hmm-smooth").mean_error_m;
  std::printf("[filter] seed 11 semantic mean error %.2f m, hmm %.2f m (%+.0f %%), hmm-smooth %.2f m (%+.0f %%)\n",
              single, online, 100 * (online / single - 1), smoothed, 100 * (smoothed / single - 1));
  EXPECT_LE(online, 0.7 * single);
  EXPECT_LT(smoothed, online);
}

// On every reported seed, neither filter is worse than the same mode unfiltered (mean error).
TEST(SyntheticFilter, IsNeverWorseThanUnfilteredOnAnySeed) {
  for (const auto& [seed, r] : results())
    for (const char* mode : {"semantic", "local", "joint", "clip-global"})
      for (const char* filter : {"+hmm", "+hmm-smooth"})
        EXPECT_LE(r.totals.at(std::string(mode) + filter).mean_error_m, r.totals.at(mode).mean_error_m)
            << "seed " << seed << " " << mode << filter;
}

double planar_distance(const Pose& a, const Pose& b) { return std::hypot(a.t[0] - b.t[0], a.t[1] - b.t[1]); }

// A spliced trajectory: the first half of the query run, then frames from a later part of the run
// in another room, as if the robot were carried there. The online filter re-localizes within 5
// frames: its match is in the query's room again (room detection's criterion).
TEST(SyntheticFilter, ReLocalizesWithinFiveFramesAfterASplice) {
  const test::TempDir dir;
  const SyntheticSequences world = write_synthetic_world(dir.path());
  const Sequence run = read_sequence(world.query, {.require_image_files = false});
  build_map(world.reference, dir / "map.sqlite", {.model = kSyntheticModel, .labels = world.labels});
  const Map map = Map::open(dir / "map.sqlite");
  const std::vector<Frame> references = map.frames();
  std::map<std::string, const Frame*> reference_by_name;
  for (const Frame& f : references) reference_by_name[f.name] = &f;

  constexpr std::size_t kSplice = 40;
  int spliced = 0;
  for (std::size_t jump = kSplice + 10; jump + 20 <= run.frames.size(); jump += 5) {
    if (run.frames[jump].room == run.frames[kSplice - 1].room) continue;  // the robot must land in another room
    std::vector<Frame> frames(run.frames.begin(), run.frames.begin() + kSplice);
    frames.insert(frames.end(), run.frames.begin() + jump, run.frames.begin() + jump + 20);
    for (const MatchMode mode : {MatchMode::Semantic, MatchMode::Joint}) {
      const Localizer localizer(map, {.top_n = 1, .mode = mode});
      Trajectory trajectory(localizer, {.filter = SequenceFilter::Hmm, .filter_motion_m = kMotion});
      const std::vector<Localization> localized = trajectory.localize(image_inputs(frames));
      std::size_t back = frames.size();
      for (std::size_t t = kSplice; t < frames.size() && back == frames.size(); ++t) {
        const Frame& match = *reference_by_name.at(localized[t].matches.at(0).reference);
        if (match.room == frames[t].room) back = t;
      }
      const double error = back < frames.size() ? planar_distance(*reference_by_name.at(localized[back].matches.at(0).reference)->pose,
                                                                   *frames[back].pose)
                                                : NAN;
      std::printf("[filter] %s: carried from %s (frame %zu) to %s (frame %zu): in the room after %zu frames, %.2f m off\n",
                  std::string(match_mode_name(mode)).c_str(), run.frames[kSplice - 1].room->c_str(), kSplice - 1,
                  run.frames[jump].room->c_str(), jump, back - kSplice, error);
      EXPECT_LT(back - kSplice, 5u) << match_mode_name(mode) << ", jump to frame " << jump;
    }
    ++spliced;
  }
  EXPECT_GE(spliced, 3);
}

}  // namespace
}  // namespace fmloc
