#include "map/map_store.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "fmloc/core.hpp"
#include "map/answer_cache.hpp"
#include "map/sqlite.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::error_of;
using test::TempDir;

constexpr int kDim = 4;

MapSettings make_settings(int dim = kDim) {
  MapSettings settings;
  settings.encoder_identity = "clip:ViT-B/32:abc123";
  settings.model_source = "synthetic:office";
  settings.logit_scale_exp = 100.0f / 3.0f;  // not exactly representable: checks the bits survive
  settings.embedding_dim = dim;
  settings.prompt_template = "a photo of a {}";
  settings.room_prompt_template = "I think I see a {l1}, a {l2} and a {l3}. Which room am I in?";
  settings.room_proposer = "vocabulary";
  settings.room_proposer_options = R"({"url":"http://127.0.0.1:8080","model":"m"})";
  settings.room_vocabulary = {"kitchen", "office", "hall \"A\"", "café"};
  settings.room_embedding_source = "clip-text";
  settings.room_embedding_options = R"({"model":"e","url":"http://127.0.0.1:8081"})";
  settings.top_k = 3;
  settings.room_candidates = 4;
  settings.theta = 0.1 + 0.2;  // 0.30000000000000004
  return settings;
}

std::vector<float> vector_of(int size, float seed) {
  std::vector<float> values(size);
  for (int i = 0; i < size; ++i) values[i] = std::sin(seed * 7.31f + static_cast<float>(i)) / 3.0f;
  return values;
}

MapLabel make_label(const std::string& text, float seed, int dim = kDim) { return {text, vector_of(dim, seed)}; }

MapFrame make_frame(const std::string& name, bool with_pose = true, std::optional<std::string> room = "office") {
  MapFrame frame;
  frame.name = name;
  frame.path = "/data/seq/" + name;
  frame.sha256 = std::string(64, 'a' + static_cast<char>(name.size() % 6));
  if (with_pose) frame.pose = Pose{{1.0 / 3.0, -2.5, 1e-300}, {0.1, 0.2, 0.3, std::sqrt(1 - 0.14)}};
  frame.true_room = std::move(room);
  return frame;
}

FrameDescription make_description(int labels, float seed, int dim = kDim) {
  return {vector_of(dim, seed), vector_of(labels, seed + 0.5f), "office", {"office", "kitchen", "hall"}};
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// A map with settings, labels "chair", "table", "lamp", three frames (b described) and a room label.
struct SampleMap {
  explicit SampleMap(const fs::path& file) : file(file) {
    MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
    labels = {make_label("chair", 1), make_label("table", 2), make_label("lamp", 3)};
    store.reset(make_settings(), labels);
    frames = {make_frame("a.png"), make_frame("b.png", false, std::nullopt), make_frame("c.png")};
    store.sync_frames(frames);
    description = make_description(3, 4);
    store.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{1, description}});
    store.put_room_labels(std::vector<MapLabel>{make_label("kitchen", 5)});
  }
  fs::path file;
  std::vector<MapLabel> labels;
  std::vector<MapFrame> frames;
  FrameDescription description;
};

// Changes the file behind the store's back, as a corrupting tool or another program would.
void run_sql(const fs::path& file, const char* sql) {
  sqlite::Database db(file, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  db.exec(sql);
}

std::vector<std::string> folder_entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

void expect_mentions(const std::string& message, const std::string& part) {
  EXPECT_NE(message.find(part), std::string::npos) << message << "\nexpected it to mention " << part;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(MapStoreTest, NewMapIsEmpty) {
  TempDir dir;
  MapStore store = MapStore::open(dir / "map.sqlite", MapStore::Mode::ReadWrite);
  EXPECT_TRUE(fs::exists(dir / "map.sqlite"));
  EXPECT_EQ(store.file(), dir / "map.sqlite");
  EXPECT_FALSE(store.settings());
  EXPECT_TRUE(store.labels().empty());
  EXPECT_TRUE(store.frames().empty());
  EXPECT_TRUE(store.room_labels().empty());
  EXPECT_FALSE(store.cached_answer("k"));
}

TEST(MapStoreTest, RoundTripsEverythingAfterReopen) {
  TempDir dir;
  const fs::path file = dir / "map.sqlite";
  // Values whose bits must survive: -0, a subnormal, infinities, a NaN (blobs keep them all).
  MapLabel odd{"odd",
               {-0.0f, std::numeric_limits<float>::denorm_min(), -std::numeric_limits<float>::infinity(),
                std::numeric_limits<float>::quiet_NaN()}};
  const std::vector<MapLabel> labels = {make_label("chair", 1), odd, make_label("", 2)};
  const std::vector<MapFrame> frames = {make_frame("a.png"), make_frame("b.png", false, std::nullopt),
                                        make_frame("c.png", true, std::nullopt), make_frame("d.png", false, "")};
  FrameDescription no_room{vector_of(kDim, 9), {0.25f, -0.0f, 1e-40f}, "", {}};
  const FrameDescription described = make_description(3, 7);
  {
    MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
    store.reset(make_settings(), labels);
    store.sync_frames(frames);
    store.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{0, described}, {3, no_room}});
    store.put_room_labels(std::vector<MapLabel>{make_label("office", 3), make_label("kitchen", 4)});
    store.put_cached_answer("gpt:abc", "kitchen\nnewline \"quoted\"");
    store.put_cached_answer("empty", "");
  }
  EXPECT_EQ(folder_entries(dir.path()), std::vector<std::string>{"map.sqlite"});  // no journal left

  for (MapStore::Mode mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite}) {
    MapStore store = MapStore::open(file, mode);
    ASSERT_TRUE(store.settings());
    const MapSettings settings = *store.settings();
    EXPECT_EQ(settings, make_settings());
    EXPECT_EQ(std::bit_cast<std::uint32_t>(settings.logit_scale_exp), std::bit_cast<std::uint32_t>(100.0f / 3.0f));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(settings.theta), std::bit_cast<std::uint64_t>(0.1 + 0.2));

    const std::vector<MapLabel> stored_labels = store.labels();
    ASSERT_EQ(stored_labels.size(), labels.size());
    for (std::size_t i = 0; i < labels.size(); ++i) {
      EXPECT_EQ(stored_labels[i].text, labels[i].text);
      EXPECT_TRUE(same_bits(stored_labels[i].embedding, labels[i].embedding)) << labels[i].text;
    }

    const std::vector<StoredFrame> stored = store.frames();
    ASSERT_EQ(stored.size(), frames.size());
    for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(stored[i].frame, frames[i]) << i;
    ASSERT_TRUE(stored[0].description);
    EXPECT_EQ(*stored[0].description, described);
    EXPECT_FALSE(stored[1].description);
    EXPECT_FALSE(stored[2].description);
    ASSERT_TRUE(stored[3].description);
    EXPECT_TRUE(same_bits(stored[3].description->cosines, no_room.cosines));
    EXPECT_EQ(stored[3].description->room, "");
    EXPECT_TRUE(stored[3].description->room_candidates.empty());

    EXPECT_EQ(store.room_labels(), (std::vector<MapLabel>{make_label("kitchen", 4), make_label("office", 3)}));
    EXPECT_EQ(store.cached_answer("gpt:abc"), "kitchen\nnewline \"quoted\"");
    EXPECT_EQ(store.cached_answer("empty"), "");
    EXPECT_FALSE(store.cached_answer("other"));
  }
}

TEST(MapStoreTest, SyncFramesKeepsLosesDeletesAndReorders) {
  TempDir dir;
  MapStore store = MapStore::open(dir / "map.sqlite", MapStore::Mode::ReadWrite);
  store.reset(make_settings(), std::vector<MapLabel>{make_label("chair", 1)});
  store.sync_frames(std::vector<MapFrame>{make_frame("a"), make_frame("b"), make_frame("c"), make_frame("d")});
  std::vector<std::pair<int, FrameDescription>> descriptions;
  for (int i = 0; i < 4; ++i) descriptions.emplace_back(i, make_description(1, static_cast<float>(i)));
  store.put_descriptions(descriptions);

  MapFrame a = make_frame("a", false, "kitchen");  // same image, new pose and room: keeps its description
  MapFrame b = make_frame("b");
  b.sha256 = std::string(64, 'f');  // the image changed: loses it
  MapFrame c = make_frame("c");
  c.path = "/elsewhere/c";  // moved: loses it
  // d is dropped; e is new.
  store.sync_frames(std::vector<MapFrame>{make_frame("e"), c, a, b});

  const std::vector<StoredFrame> frames = store.frames();
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(frames[0].frame, make_frame("e"));
  EXPECT_FALSE(frames[0].description);
  EXPECT_EQ(frames[1].frame, c);
  EXPECT_FALSE(frames[1].description);
  EXPECT_EQ(frames[2].frame, a);
  ASSERT_TRUE(frames[2].description);
  EXPECT_EQ(*frames[2].description, make_description(1, 0));
  EXPECT_EQ(frames[3].frame, b);
  EXPECT_FALSE(frames[3].description);

  // put_descriptions indexes the new order.
  store.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{0, make_description(1, 8)}});
  ASSERT_TRUE(store.frames()[0].description);
  EXPECT_EQ(*store.frames()[0].description, make_description(1, 8));

  store.sync_frames({});
  EXPECT_TRUE(store.frames().empty());
}

TEST(MapStoreTest, RejectsBadWrites) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  auto put = [&](int index, FrameDescription description) {
    return error_of([&] {
      store.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{index, description}});
    });
  };
  expect_mentions(put(3, make_description(3, 1)), "frame 3: the map has 3 frames");
  expect_mentions(put(0, make_description(2, 1)), "frame 'a.png': cosines hold 2 values, the map has 3 labels");
  expect_mentions(put(0, make_description(3, 1, kDim + 1)), "frame 'a.png': image embedding holds 5 values");
  expect_mentions(error_of([&] {
                    store.sync_frames(std::vector<MapFrame>{make_frame("x"), make_frame("x")});
                  }),
                  "frame 'x' is given twice");
  expect_mentions(error_of([&] { store.reset(make_settings(), std::vector<MapLabel>{make_label("a", 1, 3)}); }),
                  "label 'a': embedding holds 3 values, the map's embedding_dim is 4");
  expect_mentions(error_of([&] { store.put_room_labels(std::vector<MapLabel>{make_label("hall", 1, 2)}); }),
                  "room label 'hall': embedding holds 2 values");
  MapFrame nan_pose = make_frame("y");
  nan_pose.pose->q[2] = std::nan("");
  expect_mentions(error_of([&] { store.sync_frames(std::vector<MapFrame>{nan_pose}); }),
                  "frame 'y': the pose has a NaN value");
  MapSettings nan_theta = make_settings();
  nan_theta.theta = std::nan("");
  expect_mentions(error_of([&] { store.reset(nan_theta, {}); }), "a NaN logit_scale_exp or theta");
  EXPECT_EQ(store.frames().size(), 3u);
  EXPECT_EQ(store.labels(), sample.labels);

  MapStore fresh = MapStore::open(dir / "fresh.sqlite", MapStore::Mode::ReadWrite);
  expect_mentions(error_of([&] { fresh.put_room_labels(std::vector<MapLabel>{make_label("hall", 1)}); }),
                  "the map was never started");
}

TEST(MapStoreTest, AppendLabelsExtendsDescribedCosines) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  const std::vector<MapLabel> added = {make_label("sofa", 6), make_label("plant", 7)};
  // Frame 1 is the only one described; the other rows are ignored.
  store.append_labels(added, std::vector<std::vector<float>>{{}, {0.5f, -0.25f}, {9.0f}});

  std::vector<MapLabel> labels = sample.labels;
  labels.insert(labels.end(), added.begin(), added.end());
  EXPECT_EQ(store.labels(), labels);
  const std::vector<StoredFrame> frames = store.frames();
  ASSERT_TRUE(frames[1].description);
  std::vector<float> cosines = sample.description.cosines;
  cosines.insert(cosines.end(), {0.5f, -0.25f});
  EXPECT_EQ(frames[1].description->cosines, cosines);
  EXPECT_FALSE(frames[0].description);
  EXPECT_FALSE(frames[2].description);
  // New descriptions must now carry five cosines.
  expect_mentions(error_of([&] {
                    store.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{0, make_description(3, 1)}});
                  }),
                  "cosines hold 3 values, the map has 5 labels");
}

TEST(MapStoreTest, FailedAppendLeavesTheMapUnchanged) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  const std::vector<StoredFrame> before = store.frames();
  // "sofa" is inserted before "table" is found to exist; the transaction must take it back.
  const std::string message = error_of([&] {
    store.append_labels(std::vector<MapLabel>{make_label("sofa", 6), make_label("table", 7)},
                        std::vector<std::vector<float>>{{}, {1, 2}, {}});
  });
  expect_mentions(message, sample.file.string() + ": label 'table' is already in the map");
  // A wrong row for a described frame fails after the labels were inserted.
  expect_mentions(error_of([&] {
                    store.append_labels(std::vector<MapLabel>{make_label("sofa", 6)},
                                        std::vector<std::vector<float>>{{}, {1, 2}, {}});
                  }),
                  "frame 'b.png': 2 new cosines for 1 new labels");
  expect_mentions(error_of([&] {
                    store.append_labels(std::vector<MapLabel>{make_label("sofa", 6), make_label("sofa", 8)},
                                        std::vector<std::vector<float>>{{}, {1, 2}, {}});
                  }),
                  "label 'sofa' is already in the map");
  expect_mentions(error_of([&] { store.append_labels(std::vector<MapLabel>{make_label("sofa", 6)}, {}); }),
                  "0 rows of new cosines for 3 frames");

  EXPECT_EQ(store.labels(), sample.labels);
  const std::vector<StoredFrame> after = store.frames();
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) {
    EXPECT_EQ(after[i].frame, before[i].frame);
    EXPECT_EQ(after[i].description, before[i].description);
  }
  // The store still works after the rollbacks.
  store.append_labels(std::vector<MapLabel>{make_label("sofa", 6)}, std::vector<std::vector<float>>{{}, {1}, {}});
  EXPECT_EQ(store.labels().size(), 4u);
}

TEST(MapStoreTest, ResetStartsOver) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  store.put_cached_answer("k", "v");
  MapSettings settings = make_settings(2);
  settings.encoder_identity = "other";
  settings.room_vocabulary.clear();
  const std::vector<MapLabel> labels = {make_label("desk", 1, 2)};
  store.reset(settings, labels);
  EXPECT_EQ(store.settings(), settings);
  EXPECT_EQ(store.labels(), labels);
  EXPECT_TRUE(store.frames().empty());
  EXPECT_TRUE(store.room_labels().empty());
  EXPECT_FALSE(store.cached_answer("k"));
  expect_mentions(error_of([&] {
                    store.reset(settings, std::vector<MapLabel>{labels[0], labels[0]});
                  }),
                  "label 'desk' is given twice");
  EXPECT_EQ(store.labels(), labels);
}

TEST(MapStoreTest, RecordsThePrecisionOnlyWhenNotFp32) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  auto precision_rows = [&] {
    sqlite::Database db(sample.file, SQLITE_OPEN_READONLY);
    sqlite::Statement count(db, "SELECT count(*) FROM settings WHERE key = 'precision'");
    count.step();
    return count.column_int(0);
  };
  // fp32 maps hold the settings they held before precision was recorded; a map without it is fp32.
  EXPECT_EQ(precision_rows(), 0);
  EXPECT_EQ(MapStore::open(sample.file, MapStore::Mode::ReadOnly).settings()->precision, Precision::Fp32);
  MapSettings bf16 = make_settings();
  bf16.precision = Precision::Bf16;
  MapStore::open(sample.file, MapStore::Mode::ReadWrite).reset(bf16, sample.labels);
  EXPECT_EQ(precision_rows(), 1);
  EXPECT_EQ(MapStore::open(sample.file, MapStore::Mode::ReadOnly).settings(), bf16);
  run_sql(sample.file, "UPDATE settings SET value = 'fp16' WHERE key = 'precision'");
  expect_mentions(error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).settings(); }),
                  "setting 'precision' is 'fp16', not fp32 or bf16");
}

TEST(MapStoreTest, RoomLabelsKeepTheirFirstEmbeddingAndAnswersAreReplaced) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  store.put_room_labels(
      std::vector<MapLabel>{make_label("office", 1), make_label("kitchen", 9), make_label("bath", 2)});
  EXPECT_EQ(store.room_labels(),
            (std::vector<MapLabel>{make_label("bath", 2), make_label("kitchen", 5), make_label("office", 1)}));
  store.put_cached_answer("k", "first");
  store.put_cached_answer("k", "second");
  EXPECT_EQ(store.cached_answer("k"), "second");
}

TEST(MapStoreTest, ReadOnlyOnMissingFile) {
  TempDir dir;
  const fs::path file = dir / "missing.sqlite";
  expect_mentions(error_of([&] { MapStore::open(file, MapStore::Mode::ReadOnly); }),
                  file.string() + ": no such map file");
  EXPECT_FALSE(fs::exists(file));
  EXPECT_TRUE(folder_entries(dir.path()).empty());
}

TEST(MapStoreTest, RefusesFilesThatAreNotMaps) {
  TempDir dir;
  const fs::path text = dir / "notes.txt";
  const std::string text_bytes = "image,tx,ty,tz,qx,qy,qz,qw\n" + std::string(2000, 'x');
  test::write_bytes(text, text_bytes);
  for (MapStore::Mode mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite}) {
    expect_mentions(error_of([&] { MapStore::open(text, mode); }), text.string() + ": file is not a database");
  }
  EXPECT_EQ(read_file(text), text_bytes);

  const fs::path other = dir / "other.sqlite";
  run_sql(other, "CREATE TABLE t (x); INSERT INTO t VALUES (1);");
  const std::string other_bytes = read_file(other);
  for (MapStore::Mode mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite}) {
    expect_mentions(error_of([&] { MapStore::open(other, mode); }),
                    other.string() + ": an SQLite database but not an fmloc map");
  }
  EXPECT_EQ(read_file(other), other_bytes);

  const fs::path empty = dir / "empty.sqlite";
  test::write_bytes(empty, "");
  expect_mentions(error_of([&] { MapStore::open(empty, MapStore::Mode::ReadOnly); }),
                  empty.string() + ": an empty database, not an fmloc map");
  EXPECT_EQ(fs::file_size(empty), 0u);
}

TEST(MapStoreTest, RefusesANewerFormatVersion) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  run_sql(sample.file, "PRAGMA user_version = 5");
  for (MapStore::Mode mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite}) {
    expect_mentions(error_of([&] { MapStore::open(sample.file, mode); }),
                    sample.file.string() + ": map format version 5 is newer than this fmloc reads (4)");
  }
}

LocalFeatures make_features(int count, float seed) {
  LocalFeatures f;
  f.width = 640;
  f.height = 480;
  for (int i = 0; i < count; ++i) {
    f.points.push_back(seed + i);
    f.points.push_back(seed * 2 + i);
    for (int b = 0; b < 32; ++b) f.descriptors.push_back(static_cast<std::uint8_t>(seed * 10 + i * 32 + b));
  }
  return f;
}

template <class T>
long missing(const std::vector<std::optional<T>>& features) {
  return std::ranges::count_if(features, [](const auto& f) { return !f.has_value(); });
}

TEST(MapStoreTest, LocalFeaturesStayWithTheirFramesImage) {
  TempDir dir;
  MapStore store = MapStore::open(dir / "map.sqlite", MapStore::Mode::ReadWrite);
  store.reset(make_settings(), std::vector<MapLabel>{make_label("chair", 1)});
  store.sync_frames(std::vector<MapFrame>{make_frame("a"), make_frame("b"), make_frame("c")});
  store.put_local_features("orb x", std::vector<std::pair<int, LocalFeatures>>{{0, make_features(3, 1)},
                                                                               {2, make_features(0, 2)}});
  std::vector<std::optional<LocalFeatures>> features = store.local_features("orb x");
  ASSERT_EQ(features.size(), 3u);
  EXPECT_EQ(features[0], make_features(3, 1));
  EXPECT_FALSE(features[1]);
  EXPECT_EQ(features[2], make_features(0, 2));
  // Another extractor's features are not these.
  EXPECT_EQ(missing(store.local_features("orb y")), 3);

  // They follow a reordering and go with a changed image or a dropped frame.
  MapFrame c = make_frame("c");
  c.sha256 = std::string(64, 'f');
  store.sync_frames(std::vector<MapFrame>{c, make_frame("b"), make_frame("a")});
  features = MapStore::open(dir / "map.sqlite", MapStore::Mode::ReadOnly).local_features("orb x");
  ASSERT_EQ(features.size(), 3u);
  EXPECT_FALSE(features[0]);
  EXPECT_FALSE(features[1]);
  EXPECT_EQ(features[2], make_features(3, 1));
  store.sync_frames(std::vector<MapFrame>{make_frame("b")});
  store.sync_frames(std::vector<MapFrame>{make_frame("b"), make_frame("a")});
  EXPECT_EQ(missing(store.local_features("orb x")), 2);

  expect_mentions(error_of([&] {
                    store.put_local_features("orb x", std::vector<std::pair<int, LocalFeatures>>{{5, make_features(1, 1)}});
                  }),
                  "cannot store local features for frame 5: the map has 2 frames");
  store.put_local_features("orb x", std::vector<std::pair<int, LocalFeatures>>{{0, make_features(2, 3)}});
  store.reset(make_settings(), std::vector<MapLabel>{make_label("chair", 1)});
  store.sync_frames(std::vector<MapFrame>{make_frame("b")});
  EXPECT_FALSE(store.local_features("orb x")[0]);  // reset starts over
}

TEST(MapStoreTest, CorruptLocalFeaturesNameTheFrame) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore::open(sample.file, MapStore::Mode::ReadWrite)
      .put_local_features("orb", std::vector<std::pair<int, LocalFeatures>>{{2, make_features(4, 1)}});
  run_sql(sample.file, "UPDATE local_features SET features = substr(features, 1, 30)");
  expect_mentions(error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).local_features("orb"); }),
                  sample.file.string() + ": frame 'c.png': local features");
}

TEST(MapStoreTest, NetVladDescriptorsMakeAMapVersionThreeAndItsPatchesAreReadPerFrame) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  const NetVladModel model{"patchnetvlad sha256:ab", "/m.pth.tar", "speed", "{}"};
  const NetVladDescriptors d{{1, 2}, {2, 1}, {1, 2, 3, 4, 5, 6}};
  {
    MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
    EXPECT_FALSE(store.netvlad_model());
    EXPECT_FALSE(store.patch_descriptors(0, 2));
    store.put_netvlad(model, std::vector<std::pair<int, NetVladDescriptors>>{{2, d}});
  }
  EXPECT_EQ(test::query_text(sample.file, "PRAGMA user_version"), "3");
  const MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadOnly);
  EXPECT_EQ(store.netvlad_model(), model);
  const auto globals = store.netvlad_descriptors();
  EXPECT_EQ(missing(globals), 2);
  EXPECT_EQ(globals[2], d.global);
  EXPECT_EQ(store.patch_descriptors(2, 2), (NetVladDescriptors{{}, {2, 1}, {1, 2, 3, 4, 5, 6}}));
  EXPECT_EQ(store.patch_descriptor_bytes(), 4 * 3 + 4 * 6);
  expect_mentions(error_of([&] { store.patch_descriptors(2, 3); }),
                  "frame 'c.png': patch descriptors are 36 bytes, their header says 48");
  // Descriptors of another model replace them; a frame that goes takes its own along.
  {
    MapStore writer = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
    NetVladModel other = model;
    other.identity = "patchnetvlad sha256:cd";
    writer.put_netvlad(other, std::vector<std::pair<int, NetVladDescriptors>>{{0, d}});
    EXPECT_EQ(missing(writer.netvlad_descriptors()), 2);
    EXPECT_FALSE(writer.patch_descriptors(2, 2));
    writer.sync_frames(std::vector<MapFrame>{sample.frames[1], sample.frames[2]});
    EXPECT_EQ(writer.patch_descriptor_bytes(), 0);
  }
  // A version-3 schema without the NetVLAD tables is not a map's.
  run_sql(sample.file, "DROP TABLE netvlad_patches");
  EXPECT_NE(error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly); }).find("not an fmloc map"),
            std::string::npos);
}

std::vector<std::byte> bytes_of(std::string_view text) {
  const auto b = std::as_bytes(std::span(text));
  return {b.begin(), b.end()};
}

TEST(MapStoreTest, DerivedDataMakesAMapVersionFourAndGoesWithAnyChangeOfWhatItCameFrom) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  EXPECT_FALSE(store.derived("index"));
  store.put_derived("index", bytes_of("abc"));
  store.put_derived("empty", {});
  EXPECT_EQ(test::query_text(sample.file, "PRAGMA user_version"), "4");
  EXPECT_EQ(MapStore::open(sample.file, MapStore::Mode::ReadOnly).derived("index"), bytes_of("abc"));
  EXPECT_EQ(store.derived("empty"), std::vector<std::byte>{});
  store.put_derived("index", bytes_of("de"));
  EXPECT_EQ(store.derived("index"), bytes_of("de"));
  // The same frames again keep it; a moved frame, a new description or a new label takes it away.
  store.sync_frames(sample.frames);
  EXPECT_TRUE(store.derived("index"));
  std::vector<MapFrame> moved = sample.frames;
  moved[2].pose->t[0] += 1;
  store.sync_frames(moved);
  EXPECT_FALSE(store.derived("index"));
  EXPECT_FALSE(store.derived("empty"));
  const auto stays_until = [&](const std::function<void()>& write) {
    store.put_derived("index", bytes_of("f"));
    write();
    EXPECT_FALSE(store.derived("index"));
  };
  stays_until([&] { store.sync_frames(std::vector<MapFrame>{sample.frames[1], sample.frames[0]}); });
  stays_until([&] { store.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{0, sample.description}}); });
  stays_until([&] { store.append_labels(std::vector<MapLabel>{make_label("sofa", 6)}, std::vector<std::vector<float>>(2, {0.5f})); });
  stays_until([&] { store.reset(make_settings(), sample.labels); });
  // A part missing from the middle is one clear error.
  store.put_derived("index", bytes_of("g"));
  run_sql(sample.file, "UPDATE derived SET part = 1");
  expect_mentions(error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).derived("index"); }),
                  "derived data 'index' lacks its part 0");
}

TEST(MapStoreTest, AVersionOneMapGainsLocalFeaturesWhenOpenedForWriting) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  run_sql(sample.file, "DROP TABLE local_features; PRAGMA user_version = 1");
  // Read-only it stays as it is: a map without local features.
  EXPECT_EQ(missing(MapStore::open(sample.file, MapStore::Mode::ReadOnly).local_features("orb")), 3);
  MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
  EXPECT_EQ(*store.frames()[1].description, sample.description);
  store.put_local_features("orb", std::vector<std::pair<int, LocalFeatures>>{{1, make_features(2, 1)}});
  EXPECT_EQ(store.local_features("orb")[1], make_features(2, 1));
  sqlite::Database db(sample.file, SQLITE_OPEN_READONLY);
  sqlite::Statement version(db, "PRAGMA user_version");
  ASSERT_TRUE(version.step());
  EXPECT_EQ(version.column_int(0), 2);
}

TEST(MapStoreTest, RefusesATruncatedMap) {
  TempDir dir;
  const fs::path file = dir / "map.sqlite";
  {
    MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
    store.reset(make_settings(256), std::vector<MapLabel>{make_label("chair", 1, 256)});
  }
  const std::uintmax_t size = fs::file_size(file);
  ASSERT_GE(size, 3 * 4096u);
  // Cut short of the pages its header counts, it is refused before SQLite reads it; cut inside the
  // header, SQLite finds it malformed.
  for (std::uintmax_t cut : {size / 2, std::uintmax_t{60}}) {
    fs::resize_file(file, cut);
    const std::string expected =
        cut > 100 ? fmt::format("{}: the map is truncated: it has {} bytes, its header says {}; rebuild it or use a copy",
                                file.string(), cut, size)
                  : file.string() + ": database disk image is malformed";
    for (MapStore::Mode mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite})
      expect_mentions(error_of([&] { MapStore::open(file, mode); }), expected);
    EXPECT_EQ(fs::file_size(file), cut);
  }
}

TEST(MapStoreTest, ReadOnlyNeverModifiesTheFile) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  const std::string bytes = read_file(sample.file);
  const fs::file_time_type mtime = fs::last_write_time(sample.file);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // an mtime change would show
  {
    MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadOnly);
    EXPECT_TRUE(store.settings());
    EXPECT_EQ(store.labels().size(), 3u);
    EXPECT_EQ(store.frames().size(), 3u);
    EXPECT_EQ(store.room_labels().size(), 1u);
    EXPECT_FALSE(store.cached_answer("k"));
    expect_mentions(error_of([&] { store.put_cached_answer("k", "v"); }), "the map was opened read-only");
    expect_mentions(error_of([&] { store.reset(make_settings(), {}); }), "the map was opened read-only");
    expect_mentions(error_of([&] { store.sync_frames({}); }), "the map was opened read-only");
    expect_mentions(error_of([&] { store.put_descriptions({}); }), "the map was opened read-only");
    expect_mentions(error_of([&] { store.append_labels({}, {}); }), "the map was opened read-only");
    expect_mentions(error_of([&] { store.put_room_labels({}); }), "the map was opened read-only");
    EXPECT_EQ(folder_entries(dir.path()), std::vector<std::string>{"map.sqlite"});
  }
  EXPECT_EQ(read_file(sample.file), bytes);
  EXPECT_EQ(fs::last_write_time(sample.file), mtime);
  EXPECT_EQ(folder_entries(dir.path()), std::vector<std::string>{"map.sqlite"});
}

TEST(MapStoreTest, DetectsCorruptBlobSizes) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  const std::string prefix = sample.file.string() + ": ";
  auto frames_error = [&] { return error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).frames(); }); };
  auto labels_error = [&] { return error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).labels(); }); };

  run_sql(sample.file, "UPDATE frames SET cosines = zeroblob(8) WHERE name = 'b.png'");
  expect_mentions(frames_error(), prefix + "frame 'b.png': cosines hold 2 values, the map has 3 labels");
  run_sql(sample.file, "UPDATE frames SET cosines = zeroblob(12), image_embedding = zeroblob(7) WHERE name = 'b.png'");
  expect_mentions(frames_error(),
                  prefix + "frame 'b.png': image embedding is 7 bytes, not a whole number of float32 values");
  run_sql(sample.file, "UPDATE frames SET image_embedding = zeroblob(20) WHERE name = 'b.png'");
  expect_mentions(frames_error(),
                  prefix + "frame 'b.png': image embedding holds 5 values, the map's embedding_dim is 4");
  run_sql(sample.file, "UPDATE frames SET image_embedding = zeroblob(16), room = NULL WHERE name = 'b.png'");
  expect_mentions(frames_error(), prefix + "frame 'b.png': the description is incomplete");
  run_sql(sample.file, "UPDATE frames SET room = '', room_candidates = '[1' WHERE name = 'b.png'");
  expect_mentions(frames_error(), prefix + "frame 'b.png': room candidates are not a JSON list of strings");
  run_sql(sample.file, "UPDATE frames SET room_candidates = '[]', tx = NULL WHERE name = 'a.png'");
  expect_mentions(frames_error(), prefix + "frame 'a.png': the pose is incomplete");

  run_sql(sample.file, "UPDATE labels SET embedding = zeroblob(12) WHERE text = 'table'");
  expect_mentions(labels_error(), prefix + "label 'table': embedding holds 3 values, the map's embedding_dim is 4");
  run_sql(sample.file, "UPDATE room_labels SET embedding = zeroblob(20)");
  expect_mentions(error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).room_labels(); }),
                  prefix + "room label 'kitchen': embedding holds 5 values");
  run_sql(sample.file, "DELETE FROM settings WHERE key = 'theta'");
  expect_mentions(error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly).settings(); }),
                  prefix + "setting 'theta' is missing");
}

// A writer killed at any moment leaves the state of its last commit: every frame described by one
// put_descriptions call, never a mix.
TEST(MapStoreTest, KilledWriterLeavesTheLastCommittedState) {
  TempDir dir;
  const fs::path file = dir / "map.sqlite";
  constexpr int kFrames = 100, kDimension = 64;
  {
    MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
    store.reset(make_settings(kDimension), std::vector<MapLabel>{make_label("chair", 1, kDimension)});
    std::vector<MapFrame> frames;
    for (int i = 0; i < kFrames; ++i) frames.push_back(make_frame(std::to_string(i) + ".png"));
    store.sync_frames(frames);
  }
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
      for (int round = 1;; ++round) {
        std::vector<std::pair<int, FrameDescription>> descriptions;
        for (int i = 0; i < kFrames; ++i) {
          const float v = static_cast<float>(round);
          descriptions.emplace_back(i, FrameDescription{std::vector<float>(kDimension, v), {v}, "office", {}});
        }
        store.put_descriptions(descriptions);
      }
    } catch (...) {
    }
    ::_exit(1);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the writer stopped by itself";

  MapStore store = MapStore::open(file, MapStore::Mode::ReadWrite);
  const std::vector<StoredFrame> frames = store.frames();
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames));
  ASSERT_TRUE(frames[0].description) << "the writer committed nothing in 150 ms";
  const float round = frames[0].description->cosines.at(0);
  for (const StoredFrame& frame : frames) {
    ASSERT_TRUE(frame.description) << frame.frame.name;
    EXPECT_EQ(frame.description->cosines, std::vector<float>{round}) << frame.frame.name;
    EXPECT_EQ(frame.description->image_embedding, std::vector<float>(kDimension, round)) << frame.frame.name;
  }
}

// A process that dies after writing half a transaction into the file (SQLite spills it when its
// page cache is full) leaves a hot journal: a read-only open refuses the map, a writable one rolls
// the half back.
TEST(MapStoreTest, InterruptedWriteIsRolledBack) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  const std::string bytes = read_file(sample.file);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    sqlite::Database db(sample.file, SQLITE_OPEN_READWRITE);
    db.exec("PRAGMA cache_size = 1; BEGIN; UPDATE frames SET path = 'half', image_embedding = zeroblob(100000);");
    ::kill(::getpid(), SIGKILL);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const fs::path journal = sample.file.string() + "-journal";
  ASSERT_TRUE(fs::exists(journal));
  ASSERT_NE(read_file(sample.file), bytes) << "the transaction did not reach the file";

  const std::string refused = error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly); });
  expect_mentions(refused, sample.file.string() + ": an interrupted write left a journal to roll back");
  // The message names a command that recovers the map: sqlite3 FILE 'PRAGMA quick_check' opens it
  // for writing and reads it, which rolls the journal back (as the writable open below does).
  expect_mentions(refused, "roll it back with: sqlite3 " + sample.file.string() + " 'PRAGMA quick_check'");
  {
    MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadWrite);
    const std::vector<StoredFrame> frames = store.frames();
    ASSERT_EQ(frames.size(), 3u);
    for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(frames[i].frame, sample.frames[i]);
    ASSERT_TRUE(frames[1].description);
    EXPECT_EQ(*frames[1].description, sample.description);
  }
  EXPECT_FALSE(fs::exists(journal));
  EXPECT_EQ(MapStore::open(sample.file, MapStore::Mode::ReadOnly).frames().size(), 3u);
}

// A map in WAL mode makes every reader write MAP-wal and MAP-shm beside it (and fail where it may
// not write): it is refused before SQLite opens it, with the command that converts it; so is a
// map with writes left in a -wal file.
TEST(MapStoreTest, WalModeMapIsRefusedWithTheCommandThatConvertsIt) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  {
    sqlite::Database db(sample.file, SQLITE_OPEN_READWRITE);
    db.exec("PRAGMA journal_mode=WAL");
  }
  ASSERT_FALSE(fs::exists(sample.file.string() + "-wal"));  // a clean close checkpoints and removes it
  const std::string convert = "convert it with: sqlite3 " + sample.file.string() + " 'PRAGMA journal_mode=DELETE'";
  for (const auto mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite}) {
    const std::string error = error_of([&] { MapStore::open(sample.file, mode); });
    expect_mentions(error, sample.file.string() + ": the map is in WAL mode, which fmloc does not open");
    expect_mentions(error, convert);
  }
  EXPECT_FALSE(fs::exists(sample.file.string() + "-wal"));
  EXPECT_FALSE(fs::exists(sample.file.string() + "-shm"));
  {
    sqlite::Database db(sample.file, SQLITE_OPEN_READWRITE);  // what the named command does
    db.exec("PRAGMA journal_mode=DELETE");
  }
  EXPECT_EQ(MapStore::open(sample.file, MapStore::Mode::ReadOnly).frames().size(), 3u);

  // Writes left beside a map in a -wal file (a WAL writer that died, or a copied folder).
  test::write_bytes(sample.file.string() + "-wal", std::string(4096, '\x01'));
  const std::string wal = error_of([&] { MapStore::open(sample.file, MapStore::Mode::ReadOnly); });
  expect_mentions(wal, sample.file.string() + ": " + sample.file.string() + "-wal beside it holds writes");
  expect_mentions(wal, convert);
  fs::remove(sample.file.string() + "-wal");
  test::write_bytes(sample.file.string() + "-wal", "");  // an empty one holds nothing
  EXPECT_EQ(MapStore::open(sample.file, MapStore::Mode::ReadOnly).frames().size(), 3u);
}

// The lock file is created 0666 for the umask to decide, as the map beside it is.
TEST(MapStoreTest, LockFileIsCreatedForTheUmaskToDecide) {
  TempDir dir;
  const mode_t old = ::umask(0002);
  {
    const MapWriterLock lock(dir / "map.sqlite");
    struct stat st {};
    ASSERT_EQ(::stat((dir / "map.sqlite.lock").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0664u);
  }
  ::umask(old);
}

// A lock file this user cannot open for writing (another user's, 0644) says whose it is and
// whether a process holds it. As root the check runs as nobody in a child process.
TEST(MapStoreTest, LockThatCannotBeOpenedSaysWhoseItIsAndWhetherItIsHeld) {
  TempDir dir;
  ASSERT_EQ(::chmod(dir.path().c_str(), 0777), 0);
  const fs::path map = dir / "map.sqlite", lock = dir / "map.sqlite.lock";
  test::write_bytes(lock, "4242\n");
  ASSERT_EQ(::chmod(lock.c_str(), 0444), 0);
  const auto error_as_other_user = [&] {
    int out[2];
    if (::pipe(out) != 0) return std::string("pipe failed");
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::close(out[0]);
      if (::geteuid() == 0 && ::setuid(65534) != 0) ::_exit(2);
      const std::string message = error_of([&] { MapWriterLock writer(map); });
      if (::write(out[1], message.data(), message.size()) < 0) ::_exit(3);
      ::_exit(0);
    }
    ::close(out[1]);
    std::string message;
    char buffer[4096];
    for (ssize_t n; (n = ::read(out[0], buffer, sizeof buffer)) > 0;) message.append(buffer, static_cast<std::size_t>(n));
    ::close(out[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return message;
  };
  struct stat st {};
  ASSERT_EQ(::stat(lock.c_str(), &st), 0);
  const std::string owner = "the lock file belongs to uid " + std::to_string(st.st_uid);
  std::string stale = error_as_other_user();
  expect_mentions(stale, map.string() + ": cannot open the map's lock file " + lock.string() + ": Permission denied");
  expect_mentions(stale, owner);
  expect_mentions(stale, "no process holds it: it is stale");
  {
    const int fd = ::open(lock.c_str(), O_RDONLY);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::flock(fd, LOCK_EX), 0);
    const std::string held = error_as_other_user();
    expect_mentions(held, owner);
    expect_mentions(held, "process 4242 holds it");
    ::close(fd);
  }
}

// An answer cache keeps no entry larger than a server's answer can be (64 MiB): 200 MB of cached
// answers once took 2.5 GB to read. A cache file from elsewhere with one is refused naming it.
TEST(AnswerCacheTest, EntriesPastTheServerAnswerCapAreNotKept) {
  TempDir dir;
  const fs::path file = dir / "answers.sqlite";
  const std::string fits(1000, 'a'), past((std::size_t{64} << 20) + 1, 'b');
  {
    SqliteAnswerCache cache(file);
    cache.put("small", fits);
    cache.put("huge", past);
    EXPECT_EQ(cache.get("small"), fits);
    EXPECT_EQ(cache.get("huge"), std::nullopt);
  }
  EXPECT_LT(fs::file_size(file), std::uintmax_t{1} << 20);
  test::run_sql(file, "INSERT INTO answers (key, answer) VALUES ('planted', CAST(zeroblob(67108865) AS TEXT))");
  SqliteAnswerCache cache(file);
  expect_mentions(error_of([&] { cache.get("planted"); }), file.string() + ": a cached answer of 67108865 bytes");
  EXPECT_EQ(cache.get("small"), fits);
}

TEST(MapStoreTest, ReadOnlyStoreIsSharedByThreads) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  const MapStore store = MapStore::open(sample.file, MapStore::Mode::ReadOnly);
  std::vector<int> failures(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 50; ++i) {
        const std::vector<StoredFrame> frames = store.frames();
        if (frames.size() != 3 || !frames[1].description || *frames[1].description != sample.description) ++failures[t];
        if (store.labels() != sample.labels || !store.settings()) ++failures[t];
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(failures, std::vector<int>(4, 0));
}

TEST(MapStoreTest, MovesAndMovedFromIsDestructible) {
  TempDir dir;
  SampleMap sample(dir / "map.sqlite");
  MapStore a = MapStore::open(sample.file, MapStore::Mode::ReadOnly);
  MapStore b = std::move(a);
  EXPECT_EQ(b.labels(), sample.labels);
  MapStore c = MapStore::open(dir / "other.sqlite", MapStore::Mode::ReadWrite);
  c = std::move(b);
  EXPECT_EQ(c.file(), sample.file);
  EXPECT_EQ(c.frames().size(), 3u);
}

}  // namespace
}  // namespace fmloc
