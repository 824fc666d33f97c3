// The map's stored global index (fmloc map index) against exact search, on the synthetic floor:
// the same rankings when every list is searched, the index kept across opening and dropped by a
// change of the map, a broken one refused naming the map.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "fmloc/fmloc.hpp"
#include "localize/global_index.hpp"
#include "map/map_store.hpp"
#include "sim/synthetic.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

struct Floor {
  test::TempDir dir;
  std::filesystem::path map_file = dir / "map.sqlite";
  std::vector<ImageInput> queries;

  Floor() {
    const SyntheticSequences sequences = write_synthetic_world(dir.path());
    build_map(sequences.reference, map_file, {.model = kSyntheticModel, .labels = sequences.labels});
    queries = image_inputs(read_sequence(sequences.query, {.require_image_files = false}).frames);
  }

  std::vector<Localization> localize(MatchMode mode, const GlobalIndexOptions& index) const {
    return Localizer(Map::open(map_file), {.top_n = 10, .mode = mode, .index = index}).localize(queries);
  }
};

std::vector<std::vector<std::string>> references(const std::vector<Localization>& localized) {
  std::vector<std::vector<std::string>> out;
  for (const Localization& l : localized) {
    std::vector<std::string>& names = out.emplace_back();
    for (const ReferenceMatch& m : l.matches) names.push_back(m.reference);
  }
  return out;
}

// Of the exact top 10s, the share the other rankings hold.
double recall(const std::vector<Localization>& exact, const std::vector<Localization>& other) {
  int found = 0, all = 0;
  for (std::size_t q = 0; q < exact.size(); ++q)
    for (const ReferenceMatch& m : exact[q].matches) {
      ++all;
      found += std::ranges::any_of(other[q].matches, [&](const ReferenceMatch& o) { return o.reference == m.reference; });
    }
  return static_cast<double>(found) / all;
}

TEST(GlobalIndex, SearchingEveryListRanksAsExactSearch) {
  const Floor floor;
  const MapIndexSummary summary = index_map(floor.map_file, {.nlist = 8});
  EXPECT_EQ(summary.lists, 8);
  EXPECT_GT(summary.references, 100);
  for (const MatchMode mode : {MatchMode::ClipGlobal, MatchMode::Joint}) {
    const std::vector<Localization> exact = floor.localize(mode, {.kind = GlobalIndexKind::Exact});
    const std::vector<Localization> all = floor.localize(mode, {.kind = GlobalIndexKind::Ivf, .nprobe = 8});
    ASSERT_EQ(exact.size(), all.size());
    for (std::size_t q = 0; q < exact.size(); ++q) {
      ASSERT_EQ(exact[q].matches.size(), all[q].matches.size());
      for (std::size_t i = 0; i < exact[q].matches.size(); ++i) {
        EXPECT_EQ(exact[q].matches[i].reference, all[q].matches[i].reference);
        EXPECT_EQ(exact[q].matches[i].score, all[q].matches[i].score);
      }
    }
  }
  // Half the lists: the same best reference, the exact top 10 found; one list: not (the index is used).
  const std::vector<Localization> exact = floor.localize(MatchMode::ClipGlobal, {.kind = GlobalIndexKind::Exact});
  const std::vector<Localization> some = floor.localize(MatchMode::ClipGlobal, {.kind = GlobalIndexKind::Ivf, .nprobe = 4});
  EXPECT_GE(recall(exact, some), 0.99);
  for (std::size_t q = 0; q < exact.size(); ++q) EXPECT_EQ(exact[q].matches.front().reference, some[q].matches.front().reference);
  const std::vector<Localization> one = floor.localize(MatchMode::ClipGlobal, {.kind = GlobalIndexKind::Ivf, .nprobe = 1});
  EXPECT_LT(recall(exact, one), 0.99);
  // Auto uses the index from exact_below references on only.
  EXPECT_EQ(references(floor.localize(MatchMode::ClipGlobal, {.nprobe = 1})), references(exact));
  EXPECT_EQ(references(floor.localize(MatchMode::ClipGlobal, {.exact_below = 1, .nprobe = 1})), references(one));
}

TEST(GlobalIndex, StaysAcrossOpeningAndGoesWithAChangeOfTheMap) {
  const Floor floor;
  const GlobalIndexOptions ivf{.kind = GlobalIndexKind::Ivf};
  EXPECT_EQ(test::error_of([&] { floor.localize(MatchMode::ClipGlobal, ivf); }),
            floor.map_file.string() + ": the map has no global index (run fmloc map index)");
  std::string warned;
  set_log_callback([&](LogLevel, std::string_view message) { warned = message; });
  floor.localize(MatchMode::ClipGlobal, {.exact_below = 1});
  set_log_callback({});
  EXPECT_NE(warned.find("no global index: searching every one (fmloc map index builds one)"), std::string::npos) << warned;

  index_map(floor.map_file);
  EXPECT_EQ(floor.localize(MatchMode::ClipGlobal, ivf).size(), floor.queries.size());  // reopened: still there
  const std::vector<std::string> added{"umbrella stand"};
  add_labels(floor.map_file, added);
  EXPECT_EQ(test::error_of([&] { floor.localize(MatchMode::ClipGlobal, ivf); }),
            floor.map_file.string() + ": the map has no global index (run fmloc map index)");
}

TEST(GlobalIndex, MapIndexCommandStoresOneThatLocalizeUses) {
  const Floor floor;
  const test::CommandResult indexed = test::run_cli({"map", "index", floor.map_file.string(), "--index-nlist", "4"});
  ASSERT_EQ(indexed.exit_code, 0) << indexed.err;
  EXPECT_NE(indexed.err.find(floor.map_file.string() + ": "), std::string::npos) << indexed.err;
  EXPECT_NE(indexed.err.find(" references in 4 lists, "), std::string::npos) << indexed.err;
  const MapInfo info = Map::open(floor.map_file).info();
  EXPECT_EQ(IvfIndex::parse(*MapStore::open(floor.map_file, MapStore::Mode::ReadOnly).derived(kClipIndexKey),
                            info.frames, info.embedding_dim, IndexMetric::InnerProduct, "")
                .nlist(),
            4);
  EXPECT_EQ(floor.localize(MatchMode::ClipGlobal, {.kind = GlobalIndexKind::Ivf}).size(), floor.queries.size());
  const test::CommandResult bad = test::run_cli({"map", "index", floor.map_file.string(), "--index-nlist", "-1"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_EQ(bad.err, "fmloc map: error: --index-nlist must be at least 0, not -1\n");
}

TEST(GlobalIndex, ABrokenStoredIndexIsOneErrorNamingTheMap) {
  const Floor floor;
  index_map(floor.map_file, {.nlist = 4});
  std::vector<std::byte> bytes = *MapStore::open(floor.map_file, MapStore::Mode::ReadOnly).derived(kClipIndexKey);
  bytes.pop_back();
  MapStore::open(floor.map_file, MapStore::Mode::ReadWrite).put_derived(kClipIndexKey, bytes);
  EXPECT_EQ(test::error_of([&] { floor.localize(MatchMode::ClipGlobal, {.kind = GlobalIndexKind::Ivf}); }),
            fmt::format("{}: the stored global index has {} bytes, not {} (run fmloc map index again)",
                        floor.map_file.string(), bytes.size(), bytes.size() + 1));
}

}  // namespace
}  // namespace fmloc
