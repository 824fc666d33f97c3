// Localizing against several maps (issue 28, item 7): ranking across the maps is ranking in one map
// holding their references, in every mode; maps of another build are refused, naming the
// difference; the sequence filter keeps unconnected maps apart and joins them where a connection
// file says.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>

#include "filter/map_connections.hpp"
#include "filter/transitions.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/results.hpp"
#include "sim/synthetic.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

// The first `split` frames of a poses.csv folder (or the rest) as a folder of their own.
void write_part(const fs::path& from, const fs::path& to, std::size_t split, bool first) {
  std::ifstream in(from / "poses.csv");
  std::string header, line, rows;
  std::getline(in, header);
  for (std::size_t i = 0; std::getline(in, line); ++i)
    if ((i < split) == first) {
      rows += line + '\n';
    }
  fs::create_directories(to);
  test::write_bytes(to / "poses.csv", header + '\n' + rows);
}

// Each frame's ranking under the trajectory's whole-sequence decision (joint: normalized over it).
std::vector<Localization> whole(const Localizer& localizer, const std::vector<ImageInput>& frames) {
  Trajectory path(localizer);
  path.localize(frames);
  return path.whole();
}

// The same matches, names and scores, and each match of the several maps names the map holding it.
void expect_same_rankings(const std::vector<Localization>& several, const std::vector<Localization>& one,
                          const std::vector<std::vector<std::string>>& names_of_map, const std::string& what) {
  ASSERT_EQ(several.size(), one.size());
  int matches = 0;
  for (std::size_t q = 0; q < one.size(); ++q) {
    ASSERT_EQ(several[q].matches.size(), one[q].matches.size()) << what << " frame " << q;
    for (std::size_t r = 0; r < one[q].matches.size(); ++r, ++matches) {
      const ReferenceMatch &a = several[q].matches[r], &b = one[q].matches[r];
      EXPECT_EQ(a.reference, b.reference) << what << " frame " << q << " rank " << r;
      EXPECT_EQ(a.score, b.score) << what << " frame " << q << " rank " << r;
      EXPECT_EQ(a.object_score, b.object_score);
      EXPECT_EQ(b.map, "");
      const std::size_t map = a.map == "a.fmloc" ? 0 : 1;
      EXPECT_TRUE(a.map == "a.fmloc" || a.map == "b.fmloc") << a.map;
      EXPECT_NE(std::ranges::find(names_of_map[map], a.reference), names_of_map[map].end()) << a.reference;
    }
  }
  EXPECT_GT(matches, 0) << what;
}

std::vector<std::string> names(const Map& map) {
  std::vector<std::string> out;
  for (const Frame& f : map.frames()) out.push_back(f.name);
  return out;
}

class SeveralMaps : public testing::Test {
 protected:
  void SetUp() override {
    world_ = write_synthetic_world(dir_.path());
    const std::size_t frames = read_sequence(world_.reference, {.require_image_files = false}).frames.size();
    write_part(world_.reference, dir_ / "ref_a", frames / 2, true);
    write_part(world_.reference, dir_ / "ref_b", frames / 2, false);
    const MapBuildOptions o{.model = kSyntheticModel, .labels = world_.labels};
    build_map(world_.reference, dir_ / "whole.fmloc", o);
    build_map(dir_ / "ref_a", dir_ / "a.fmloc", o);
    build_map(dir_ / "ref_b", dir_ / "b.fmloc", o);
    maps_ = {Map::open(dir_ / "a.fmloc"), Map::open(dir_ / "b.fmloc")};
  }
  std::vector<ImageInput> queries() const {
    return image_inputs(read_queries(maps_[0], world_.query).frames);
  }
  test::TempDir dir_;
  SyntheticSequences world_;
  std::vector<Map> maps_;
};

TEST_F(SeveralMaps, RankAsOneMapHoldingTheirReferencesInEveryMode) {
  const Map one = Map::open(dir_ / "whole.fmloc");
  ASSERT_EQ(maps_[0].size() + maps_[1].size(), one.size());
  const std::vector<std::vector<std::string>> names_of_map = {names(maps_[0]), names(maps_[1])};
  const std::vector<ImageInput> frames = queries();
  for (const MatchMode mode : {MatchMode::Semantic, MatchMode::Local, MatchMode::Joint, MatchMode::ClipGlobal}) {
    const LocalizerOptions o{.top_n = 5, .mode = mode};
    const Localizer several(maps_, o), single(one, o);
    EXPECT_EQ(several.maps().size(), 2u);
    expect_same_rankings(several.localize(frames), single.localize(frames), names_of_map,
                         std::string(match_mode_name(mode)));
    expect_same_rankings(whole(several, frames), whole(single, frames), names_of_map,
                         std::string(match_mode_name(mode)) + " over the trajectory");
    const Matrix a = several.scores(frames), b = single.scores(frames);
    ASSERT_EQ(a.data.size(), b.data.size());
    for (std::size_t i = 0; i < a.data.size(); ++i)
      if (std::isnan(b.data[i]))
        EXPECT_TRUE(std::isnan(a.data[i])) << match_mode_name(mode) << " score " << i;
      else
        EXPECT_EQ(a.data[i], b.data[i]) << match_mode_name(mode) << " score " << i;
  }
}

TEST_F(SeveralMaps, RefuseMapsOfAnotherBuildNamingTheDifference) {
  build_map(dir_ / "ref_b", dir_ / "other.fmloc",
            {.model = kSyntheticModel, .labels = world_.labels, .theta = 0.5});
  const std::vector<Map> mixed = {maps_[0], Map::open(dir_ / "other.fmloc")};
  const std::string error = test::error_of([&] { Localizer(mixed, {}); });
  EXPECT_NE(error.find("several maps: the maps are not of one build: theta differs: "), std::string::npos) << error;
  EXPECT_NE(error.find("other.fmloc has 0.5"), std::string::npos) << error;

  build_map(dir_ / "ref_b", dir_ / "model.fmloc", {.model = synthetic_model(3), .labels = world_.labels});
  const std::vector<Map> models = {maps_[0], Map::open(dir_ / "model.fmloc")};
  EXPECT_NE(test::error_of([&] { Localizer(models, {}); }).find("model identity differs"), std::string::npos);

  // Results name maps by file name: two of one name are refused.
  fs::create_directories(dir_ / "copy");
  test::copy_file(dir_ / "a.fmloc", dir_ / "copy" / "a.fmloc");
  const std::vector<Map> same_name = {maps_[0], Map::open(dir_ / "copy" / "a.fmloc")};
  EXPECT_NE(test::error_of([&] { Localizer(same_name, {}); }).find("two maps are named a.fmloc"), std::string::npos);
}

TEST_F(SeveralMaps, ResultsNameTheMapInALastColumnThatReadsBack) {
  const Localizer several(maps_, {.top_n = 2});
  std::vector<ResultRow> rows;
  const std::vector<ImageInput> frames = queries();
  for (const ImageInput& frame : frames)
    for (ResultRow& row : result_rows(frame.name(), several.localize(frame))) rows.push_back(std::move(row));
  write_results_csv(dir_ / "RESULTS.csv", rows);
  const std::string text = read_file(dir_ / "RESULTS.csv");
  EXPECT_EQ(text.substr(0, text.find('\n')), "query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw,map");
  const std::vector<ResultRow> back = read_results_csv(dir_ / "RESULTS.csv");
  ASSERT_EQ(back.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(back[i].map, rows[i].map);
  EXPECT_TRUE(std::ranges::any_of(back, [](const ResultRow& r) { return r.map == "b.fmloc"; }));
}

// The filter's transitions over several maps: each map's own, none between them, but where joined.
TEST(SeveralMapsTransitions, KeepUnconnectedMapsApartAndJoinThemAtALink) {
  std::vector<ReferencePlace> a, b;
  for (int i = 0; i < 4; ++i) a.push_back({std::array<double, 3>{double(i), 0, 0}, std::nullopt});
  for (int i = 0; i < 3; ++i) b.push_back({std::array<double, 3>{double(i), 0, 0}, std::nullopt});  // the same place, another floor
  const std::vector<TransitionGraph> parts = {TransitionGraph::of_places(a, 1), TransitionGraph::of_places(b, 1)};
  const TransitionGraph apart = TransitionGraph::joined(parts, {});
  ASSERT_EQ(apart.size(), 7);
  for (int i = 0; i < 7; ++i)
    for (const Transition& t : apart.from(i)) EXPECT_EQ(i < 4, t.state < 4) << i << " -> " << t.state;
  // Each part's rows are its own graph's.
  for (const Transition& t : apart.from(5)) {
    const auto own = std::ranges::find(parts[1].from(1), t.state - 4, &Transition::state);
    ASSERT_NE(own, parts[1].from(1).end());
    EXPECT_NEAR(t.probability, own->probability, 1e-9);
  }

  const TransitionGraph::Link stairs[] = {{3, 4}};
  const TransitionGraph joined = TransitionGraph::joined(parts, stairs);
  int crossing = 0;
  for (int i = 0; i < 7; ++i) {
    double sum = 0;
    for (const Transition& t : joined.from(i)) {
      sum += t.probability;
      if ((i < 4) != (t.state < 4)) {
        ++crossing;
        EXPECT_TRUE((i == 3 && t.state == 4) || (i == 4 && t.state == 3));
        EXPECT_GT(t.probability, 0.05);
      }
    }
    EXPECT_NEAR(sum, 1, 1e-6) << i;  // still doubly stochastic (symmetric)
  }
  EXPECT_EQ(crossing, 2);
  const TransitionGraph::Link outside[] = {{3, 7}};
  EXPECT_NE(test::error_of([&] { TransitionGraph::joined(parts, outside); }).find("out of range"), std::string::npos);
}

TEST_F(SeveralMaps, AConnectionChangesTheFilteredPosteriors) {
  const std::vector<Frame> a = maps_[0].frames(), b = maps_[1].frames();
  test::write_bytes(dir_ / "joins.csv", "map_a,frame_a,map_b,frame_b\na.fmloc," + a.back().name + ",b.fmloc," +
                                            b.front().name + "\n");
  const Localizer apart(maps_, {.top_n = 1});
  const Localizer joined(maps_, {.top_n = 1, .map_connections = dir_ / "joins.csv"});
  const std::vector<ImageInput> frames = queries();
  const auto posteriors = [&](const Localizer& l) {
    Trajectory path(l, {.filter = SequenceFilter::HmmSmooth, .filter_motion_m = 1.5});
    path.localize(frames);
    return path.whole();
  };
  const std::vector<Localization> without = posteriors(apart), with = posteriors(joined);
  ASSERT_EQ(without.size(), with.size());
  std::set<std::string> visited;
  int changed = 0;
  for (std::size_t q = 0; q < with.size(); ++q) {
    ASSERT_TRUE(without[q].known() && with[q].known());
    visited.insert(without[q].matches[0].map);
    changed += with[q].matches[0].score != without[q].matches[0].score;
  }
  // The query run walks the whole floor, which the two maps split: the filter follows it into
  // both, apart (by its uniform floor) or joined, and the connection moves the posteriors.
  EXPECT_EQ(visited, (std::set<std::string>{"a.fmloc", "b.fmloc"}));
  EXPECT_GT(changed, 0);
}

TEST_F(SeveralMaps, ConnectionFileErrorsNameTheFileAndLine) {
  const fs::path file = dir_ / "joins.csv";
  const auto error = [&](const std::string& text) {
    test::write_bytes(file, text);
    return test::error_of([&] { Localizer(maps_, {.map_connections = file}); });
  };
  const std::string name = maps_[0].frames().front().name;
  EXPECT_EQ(error("a,b,c,d\n"), file.string() + ":1: expected the header map_a,frame_a,map_b,frame_b");
  EXPECT_EQ(error(""), file.string() + ":1: expected the header map_a,frame_a,map_b,frame_b");
  EXPECT_EQ(error("map_a,frame_a,map_b,frame_b\na.fmloc,x\n"),
            file.string() + ":2: 2 fields, expected 4 (map_a,frame_a,map_b,frame_b)");
  EXPECT_EQ(error("map_a,frame_a,map_b,frame_b\na.fmloc,,b.fmloc,y\n"), file.string() + ":2: frame_a is empty");
  EXPECT_EQ(error("map_a,frame_a,map_b,frame_b\n\na.fmloc," + name + ",c.fmloc,y\n"),
            file.string() + ":3: no map is named \"c.fmloc\" (the maps are a.fmloc, b.fmloc)");
  EXPECT_EQ(error("map_a,frame_a,map_b,frame_b\nb.fmloc," + name + ",a.fmloc," + name + "\n"),
            file.string() + ":2: \"b.fmloc\" has no reference frame \"" + name + "\"");
  EXPECT_NE(test::error_of([&] { Localizer(maps_[0], {.map_connections = file}); }).find("one map is given"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { Localizer(maps_, {.map_connections = dir_ / "missing.csv"}); }).find("missing.csv"),
            std::string::npos);
}

}  // namespace
}  // namespace fmloc
