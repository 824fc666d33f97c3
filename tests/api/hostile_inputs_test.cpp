// Files and servers from other people: each defect a hostile input once found, fed again, with the
// outcome fmloc must give (one clear error, nothing leaked, nothing lost).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <jpeglib.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <future>
#include <string>

#include "clip/model_config.hpp"
#include "clip/tokenizer.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/core.hpp"
#include "fmloc/fmloc.hpp"
#include "sim/synthetic.hpp"
#include "image/decode.hpp"
#include "io/data_files.hpp"
#include "io/safetensors.hpp"
#include "map/map_store.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::error_of;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// A synthetic map: built in milliseconds, with the same store as any other.
struct SyntheticMap {
  test::TempDir dir;
  SyntheticSequences world = write_synthetic_world(dir.path());
  fs::path file = dir / "map.fmloc";
  SyntheticMap() { build_map(world.reference, file, {.model = kSyntheticModel, .labels = world.labels}); }
};

// ---- JSON nested a million levels deep ---------------------------------------------------------

TEST(HostileJson, DeeplyNestedJsonIsAnErrorNotAStackOverflow) {
  test::TempDir dir;
  const std::string nested(1'000'000, '[');
  // A safetensors header.
  std::string file(8, '\0');
  const std::uint64_t length = nested.size();
  for (int i = 0; i < 8; ++i) file[i] = static_cast<char>((length >> (8 * i)) & 0xff);
  test::write_bytes(dir / "model.safetensors", file + nested);
  EXPECT_TRUE(contains(error_of([&] { SafetensorsFile(dir / "model.safetensors"); }), "nested deeper than 64 levels"));
  // A config file, where an error message would have dumped the value.
  test::write_bytes(dir / "config.json", "{\"text_config\": {\"hidden_size\": " + nested + "}}");
  EXPECT_TRUE(contains(error_of([&] { read_hf_config(dir / "config.json"); }), "nested deeper than 64 levels"));
  test::write_bytes(dir / "config.json", "{\"vision_config\": {}, \"text_config\": {\"hidden_size\": " +
                                             std::string(60, '[') + std::string(60, ']') + "}}");
  const std::string shallow = error_of([&] { read_hf_config(dir / "config.json"); });
  EXPECT_TRUE(contains(shallow, "hidden_size must be a positive integer, found an array of 1 values")) << shallow;
}

// ---- Geometry whose sizes overflow -------------------------------------------------------------

std::string hf_config(int image, int patch, int vision_width, int vision_layers, int text_width, int text_layers) {
  return fmt::format(R"({{"model_type": "clip", "projection_dim": 768,
    "text_config": {{"hidden_size": {}, "intermediate_size": {}, "num_hidden_layers": {}, "num_attention_heads": 16}},
    "vision_config": {{"hidden_size": {}, "intermediate_size": {}, "num_hidden_layers": {}, "num_attention_heads": 16,
                       "image_size": {}, "patch_size": {}}}}})",
                     text_width, 4 * text_width, text_layers, vision_width, 4 * vision_width, vision_layers, image, patch);
}

TEST(HostileModel, GeometryPastTheCapsIsRefusedAndTheLargestCheckpointsFit) {
  test::TempDir dir;
  // ~1 MB of weights would have made the pixel buffer's size wrap: 3 * 37888^2 overflows an int.
  test::write_bytes(dir / "config.json", hf_config(37888, 148, 768, 12, 512, 12));
  EXPECT_EQ(error_of([&] { read_hf_config(dir / "config.json"); }),
            (dir / "config.json").string() + ": image size 37888 is larger than fmloc's limit of 1024");
  test::write_bytes(dir / "config.json", hf_config(224, 32, 768, 200, 512, 12));
  EXPECT_TRUE(contains(error_of([&] { read_hf_config(dir / "config.json"); }), "vision layers 200"));
  test::write_bytes(dir / "config.json", hf_config(1024, 1, 768, 12, 512, 12));
  EXPECT_TRUE(contains(error_of([&] { read_hf_config(dir / "config.json"); }), "patches per image 1048576"));
  // ViT-L/14@336 (openai/clip-vit-large-patch14-336).
  test::write_bytes(dir / "config.json", hf_config(336, 14, 1024, 24, 768, 12));
  const ClipGeometry large = read_hf_config(dir / "config.json");
  EXPECT_EQ(large.grid(), 24);
  // OpenCLIP ViT-bigG/14: width 1664 x 48 layers, MLP ratio 4.9231, text 1280 x 32.
  test::write_bytes(dir / "open_clip_config.json", R"({"model_cfg": {"embed_dim": 1280,
    "vision_cfg": {"image_size": 224, "layers": 48, "width": 1664, "head_width": 104, "mlp_ratio": 4.9231, "patch_size": 14},
    "text_cfg": {"context_length": 77, "vocab_size": 49408, "width": 1280, "heads": 20, "layers": 32}}})");
  const ClipGeometry big = read_open_clip_config(dir / "open_clip_config.json").geometry;
  EXPECT_EQ(big.vision.layers, 48);
  EXPECT_EQ(big.vision.mlp_hidden, 8192);
  test::write_bytes(dir / "open_clip_config.json", R"({"embed_dim": 512,
    "vision_cfg": {"width": 768, "mlp_ratio": 1e300}, "text_cfg": {}})");
  EXPECT_TRUE(contains(error_of([&] { read_open_clip_config(dir / "open_clip_config.json"); }), "mlp_ratio gives an MLP width"));
}

// ---- Maps from other people --------------------------------------------------------------------

TEST(HostileMap, ViewsTriggersAndForeignTablesAreRefusedAtOnce) {
  const SyntheticMap base;
  const auto tampered = [&](const std::string& name, const std::string& sql) {
    const fs::path copy = base.dir / name;
    fs::copy_file(base.file, copy);
    test::run_sql(copy, sql);
    return copy;
  };
  // A frames VIEW over an endless recursive CTE would hang every reader.
  const fs::path endless = tampered("endless.fmloc",
                                    "ALTER TABLE frames RENAME TO real_frames; CREATE VIEW frames AS WITH RECURSIVE "
                                    "n(x) AS (SELECT 0 UNION ALL SELECT x + 1 FROM n) SELECT x AS position FROM n;");
  const auto start = std::chrono::steady_clock::now();
  const std::string message = error_of([&] { Map::open(endless); });
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  EXPECT_TRUE(contains(message, endless.string() + ": not an fmloc map")) << message;
  const fs::path trigger = tampered("trigger.fmloc",
                                    "CREATE TRIGGER t AFTER UPDATE ON frames BEGIN DELETE FROM labels; END;");
  EXPECT_TRUE(contains(error_of([&] { map_info(trigger); }), "a trigger 't' a map does not have"));
  const fs::path extra = tampered("extra.fmloc", "CREATE TABLE notes (x TEXT);");
  EXPECT_TRUE(contains(error_of([&] { Map::open(extra); }), "a table 'notes' a map does not have"));
  const fs::path column = tampered("column.fmloc", "ALTER TABLE frames ADD COLUMN extra TEXT;");
  EXPECT_TRUE(contains(error_of([&] { Map::open(column); }), "a table 'frames' a map does not have"));
}

// Found by fuzz/map_store_fuzz.cpp: a map whose index disagrees with its table (one byte of an
// index entry changed) read back an answer that cached_answers() listed but cached_answer() of its
// key could not find. Opening the map now checks every page and index.
TEST(HostileMap, AnIndexThatDisagreesWithItsTableIsOneClearError) {
  const SyntheticMap base;
  const fs::path map = base.dir / "index.fmloc";
  fs::copy_file(base.file, map);
  test::run_sql(map, "INSERT INTO answers (key, answer) VALUES ('key-of-one-answer', 'its-answer')");
  std::string bytes = read_file(map);
  // The table's row holds the key and then the answer; the index's entry the key alone.
  std::size_t entry = bytes.find("key-of-one-answer");
  ASSERT_NE(entry, std::string::npos);
  if (bytes.compare(entry + 17, 10, "its-answer") == 0) entry = bytes.find("key-of-one-answer", entry + 1);
  ASSERT_NE(entry, std::string::npos);
  bytes[entry + 16] = 'x';  // the index now has "key-of-one-answex", the table "key-of-one-answer"
  write_file_atomic(map, bytes);
  for (const auto mode : {MapStore::Mode::ReadOnly, MapStore::Mode::ReadWrite}) {
    const std::string message = error_of([&] { MapStore::open(map, mode); });
    EXPECT_TRUE(contains(message, map.string() + ": the map is damaged (row ")) << message;
  }
  const auto info = test::run_cli({"map", "info", map.string()});
  EXPECT_EQ(info.exit_code, 1);
  EXPECT_TRUE(contains(info.err, "missing from index sqlite_autoindex_answers_1); rebuild it or use a copy")) << info.err;
  EXPECT_EQ(std::count(info.err.begin(), info.err.end(), '\n'), 1) << info.err;
}

// A reader does not run PRAGMA integrity_check over the frames table (it would read a million
// frames twice): frames() compares the name index with the names it read.
TEST(HostileMap, AFrameIndexThatDisagreesWithItsTableIsOneClearErrorOnOpen) {
  const SyntheticMap base;
  const fs::path map = base.dir / "frame-index.fmloc";
  fs::copy_file(base.file, map);
  std::string bytes = read_file(map);
  // The name is in the table's row before the path ('/...'), at the end of the path, and in the
  // index's entry, before the row id.
  const std::string name = "ref_0007.png";
  std::size_t entry = bytes.find(name);
  while (entry != std::string::npos && (bytes[entry - 1] == '/' || bytes[entry + name.size()] == '/'))
    entry = bytes.find(name, entry + 1);
  ASSERT_NE(entry, std::string::npos);
  bytes[entry + name.size() - 1] = 'x';  // the index now has "ref_0007.pnx", still in order
  write_file_atomic(map, bytes);
  EXPECT_EQ(error_of([&] { Map::open(map); }),
            map.string() + ": the map is damaged (index sqlite_autoindex_frames_1 disagrees with the frames table at "
                           "'ref_0007.pnx'); rebuild it or use a copy");
  // A writer checks the whole file on open, as before.
  EXPECT_TRUE(contains(error_of([&] { MapStore::open(map, MapStore::Mode::ReadWrite); }),
                       "missing from index sqlite_autoindex_frames_1); rebuild it or use a copy"));
  const auto exported = test::run_cli({"map", "export", map.string(), "--out", (base.dir / "out.csv").string()});
  EXPECT_EQ(exported.exit_code, 1);
  EXPECT_EQ(std::count(exported.err.begin(), exported.err.end(), '\n'), 1) << exported.err;
}

TEST(HostileMap, FramePositionsMustRunFromZeroWithoutGaps) {
  const SyntheticMap base;
  for (const char* sql : {"UPDATE frames SET position = 1000 WHERE position = 5",
                          "UPDATE frames SET position = -1 WHERE position = 0"}) {
    SCOPED_TRACE(sql);
    const fs::path copy = base.dir / "gapped.fmloc";
    fs::copy_file(base.file, copy, fs::copy_options::overwrite_existing);
    test::run_sql(copy, sql);
    EXPECT_TRUE(contains(error_of([&] { Map::open(copy); }), "the frames table's positions are not 0..199"));
    EXPECT_TRUE(contains(error_of([&] { map_info(copy); }), copy.string()));
  }
}

TEST(HostileMap, OneWriterAtATimeAndWritesLandOnTheFrameTheyWereFor) {
  const SyntheticMap base;
  MapStore writer = MapStore::open(base.file, MapStore::Mode::ReadWrite);
  const std::string second = error_of([&] { MapStore::open(base.file, MapStore::Mode::ReadWrite); });
  EXPECT_TRUE(contains(second, "another fmloc is writing this map (process " + std::to_string(::getpid()))) << second;
  EXPECT_NO_THROW(MapStore::open(base.file, MapStore::Mode::ReadOnly));  // readers are welcome
  const std::vector<StoredFrame> frames = writer.frames();
  // Someone changes the map behind the writer's back (not through fmloc, which the lock stops).
  test::run_sql(base.file, "UPDATE frames SET sha256 = 'changed' WHERE position = 3");
  const std::string write = error_of([&] {
    writer.put_descriptions(std::vector<std::pair<int, FrameDescription>>{{3, *frames[3].description}});
  });
  EXPECT_TRUE(contains(write, "cannot store a description for frame '" + frames[3].frame.name +
                                  "': the map no longer holds it with the image it had"))
      << write;
}

TEST(HostileMap, ReadingNeverMigratesAVersionOneMap) {
  const SyntheticMap base;
  test::run_sql(base.file, "DROP TABLE local_features; PRAGMA user_version = 1;");
  const std::string before = read_file(base.file);
  const Localizer localizer(Map::open(base.file));
  const Sequence queries = read_sequence(base.world.query, {.require_image_files = false});
  EXPECT_TRUE(localizer.localize(image_inputs(queries.frames).front()).known());
  EXPECT_EQ(map_info(base.file).with_local_features, 0);
  // Local matching on the synthetic world needs no stored features (they are simulated).
  EXPECT_TRUE(Localizer(Map::open(base.file), {.mode = MatchMode::Local}).localize(image_inputs(queries.frames).front()).known());
  EXPECT_EQ(read_file(base.file), before);
  EXPECT_EQ(test::query_text(base.file, "PRAGMA user_version"), "1");
}

TEST(HostileMap, AddingLabelsToAMapThatIsNotThereCreatesNothing) {
  test::TempDir dir;
  EXPECT_EQ(error_of([&] { add_labels(dir / "typo.fmloc", std::vector<std::string>{"sofa"}); }),
            (dir / "typo.fmloc").string() + ": no such map");
  EXPECT_FALSE(fs::exists(dir / "typo.fmloc"));
}

TEST(HostileMap, InvalidUtf8RoomNamesBecomeReplacementCharactersInCsvAndJson) {
  const SyntheticMap base;
  test::run_sql(base.file, "UPDATE frames SET room = CAST(X'6B697463FF68656E' AS TEXT) WHERE position = 0");
  export_map(base.file, base.dir / "export.csv");
  EXPECT_TRUE(contains(read_file(base.dir / "export.csv"), "kitc\xEF\xBF\xBDhen"));
  // A query sequence with such a room label, evaluated: the JSON is valid UTF-8.
  const Map map = Map::open(base.file);
  Sequence queries = read_sequence(base.world.query, {.require_image_files = false});
  queries.frames[0].room = std::string("off\xC3ice");
  std::vector<ResultRow> rows;
  for (const Frame& f : queries.frames) rows.push_back({.query = f.name, .reference = map.frames()[0].name});
  const std::string json = to_json(evaluate(map, rows, queries));
  EXPECT_TRUE(contains(json, "off\\ufffdice") || contains(json, "off\xEF\xBF\xBDice")) << json.substr(0, 300);
}

// ---- Sequences ---------------------------------------------------------------------------------

TEST(HostileSequence, ImageNamesMayNotClimbOutOfTheFolder) {
  test::TempDir dir;
  fs::create_directories(dir / "seq");
  test::write_bytes(dir / "secret.jpg", "not for the map");
  test::write_bytes(dir / "seq" / "poses.csv", "image,tx,ty,tz,qx,qy,qz,qw\n../secret.jpg,0,0,0,0,0,0,1\n");
  EXPECT_TRUE(contains(error_of([&] { read_sequence(dir / "seq"); }), "image \"../secret.jpg\" climbs out of the folder"));
  test::write_bytes(dir / "seq" / "poses.csv", "image,tx,ty,tz,qx,qy,qz,qw\n/etc/passwd,0,0,0,0,0,0,1\n");
  EXPECT_TRUE(contains(error_of([&] { read_sequence(dir / "seq"); }), "is not a path relative to the folder"));
}

// ---- Atomic writes -----------------------------------------------------------------------------

TEST(HostileFiles, AtomicWritesDoNotFollowPlantedSymlinks) {
  test::TempDir dir;
  test::write_bytes(dir / "victim", "precious");
  // The temporary name fmloc once used, planted as a symlink to the victim: never written through.
  fs::create_symlink(dir / "victim", dir / ("out.csv.tmp-" + std::to_string(::getpid())));
  write_file_atomic(dir / "out.csv", "results");
  EXPECT_EQ(read_file(dir / "out.csv"), "results");
  EXPECT_EQ(read_file(dir / "victim"), "precious");
  // A symlink at the target is replaced by the file, the file it pointed to left alone.
  fs::create_symlink(dir / "victim", dir / "linked.csv");
  write_file_atomic(dir / "linked.csv", "results");
  EXPECT_FALSE(fs::is_symlink(dir / "linked.csv"));
  EXPECT_EQ(read_file(dir / "victim"), "precious");
  // Nothing but the files is left in the folder (no temporary).
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 4);
}

// A FIFO named as a file fmloc reads must not block the open (nobody ever writes it), and a
// folder, a device or a symlink to one is no empty file: each is refused naming the file.
TEST(HostileFiles, FifosFoldersAndDevicesAreRefusedNamingTheFile) {
  test::TempDir dir;
  fs::create_directories(dir / "sequence");
  ASSERT_EQ(::mkfifo((dir / "sequence" / "poses.csv").c_str(), 0644), 0);
  auto reading = std::async(std::launch::async, [&] {
    return test::error_of([&] { read_sequence(dir / "sequence", {.require_image_files = false}); });
  });
  if (reading.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
    ADD_FAILURE() << "reading a FIFO poses.csv blocked";
    const int fd = ::open((dir / "sequence" / "poses.csv").c_str(), O_WRONLY);  // lets the reader go
    if (fd >= 0) ::close(fd);
  }
  const std::string fifo = reading.get();
  EXPECT_NE(fifo.find((dir / "sequence" / "poses.csv").string() + ": a FIFO, not a regular file"), std::string::npos)
      << fifo;

  fs::create_symlink("/dev/null", dir / "config.json");
  const std::string device = test::error_of([&] { read_file(dir / "config.json"); });
  EXPECT_NE(device.find((dir / "config.json").string() +
                        ": a character device (a symbolic link to /dev/null), not a regular file"),
            std::string::npos)
      << device;
  fs::create_directories(dir / "folder.toml");
  const std::string folder = test::error_of([&] { read_file(dir / "folder.toml"); });
  EXPECT_NE(folder.find((dir / "folder.toml").string() + ": a folder, not a regular file"), std::string::npos)
      << folder;
  // A model file that is mapped, not read, is opened the same way.
  ASSERT_EQ(::mkfifo((dir / "model.safetensors").c_str(), 0644), 0);
  auto mapping = std::async(std::launch::async, [&] {
    return test::error_of([&] { SafetensorsFile file(dir / "model.safetensors"); });
  });
  if (mapping.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
    ADD_FAILURE() << "mapping a FIFO model.safetensors blocked";
    const int fd = ::open((dir / "model.safetensors").c_str(), O_WRONLY);
    if (fd >= 0) ::close(fd);
  }
  const std::string mapped = mapping.get();
  EXPECT_NE(mapped.find("model.safetensors: a FIFO, not a regular file"), std::string::npos) << mapped;
}

// Each kind of file is read up to its cap (docs/security.md), past it one error names the file and
// the cap; a file whose size says 0 (/proc) is read to its end all the same.
TEST(HostileFiles, ReadsStopAtTheCapOfTheirKind) {
  test::TempDir dir;
  test::write_bytes(dir / "big.csv", std::string((2u << 20) + 1, 'x'));
  const std::string big = test::error_of([&] { read_file(dir / "big.csv", 2u << 20); });
  EXPECT_NE(big.find((dir / "big.csv").string() + ": 2097153 bytes, more than the 2 MiB fmloc reads for this kind of file"),
            std::string::npos)
      << big;
  EXPECT_EQ(read_file(dir / "big.csv").size(), (2u << 20) + 1);
  EXPECT_NE(read_file("/proc/self/status").find("Name:"), std::string::npos);
  // A 17 MiB vocab.json or label list is no CLIP vocabulary: refused before it is parsed.
  test::write_bytes(dir / "vocab.json", "{" + std::string(17u << 20, ' ') + "}");
  const std::string vocab = test::error_of([&] { Tokenizer::from_hf_files(dir / "vocab.json", dir / "merges.txt"); });
  EXPECT_NE(vocab.find("vocab.json: 17825794 bytes, more than the 16 MiB"), std::string::npos) << vocab;
  test::write_bytes(dir / "labels.txt", std::string(17u << 20, 'a'));
  const std::string labels = test::error_of([&] { read_label_file(dir / "labels.txt"); });
  EXPECT_NE(labels.find("labels.txt: 17825792 bytes, more than the 16 MiB"), std::string::npos) << labels;
}

// ---- Tokenizer ---------------------------------------------------------------------------------

TEST(HostileText, AHugeWordAndAHugeTextTokenizeInLinearTime) {
  const Tokenizer tokenizer = Tokenizer::from_bpe_file(find_data_file("bpe_simple_vocab_16e6.txt.gz"));
  // BPE is quadratic in a piece's length: 200,000 letters took hours before pieces were cut.
  const std::vector<std::int32_t> word = tokenizer.encode(std::string(200'000, 'a'));
  EXPECT_GT(word.size(), 200'000u / Tokenizer::kMaxBpePiece);
  // Encoding stops once the context is full: a 20 MB text costs no more than its first pieces.
  std::string text;
  for (int i = 0; i < 2'000'000; ++i) text += "chair ";
  const std::vector<std::int32_t> ids = tokenizer.encode(text, 77);
  EXPECT_EQ(ids.size(), 78u);
  EXPECT_EQ(fit_to_context(ids, 77, tokenizer.eot_id()),
            fit_to_context(tokenizer.encode(std::string_view(text).substr(0, 600)), 77, tokenizer.eot_id()));
}

// ---- Images ------------------------------------------------------------------------------------

// A progressive JPEG of a flat gray image whose last AC scan is repeated `repeats` times: each copy
// is a few bytes (all blocks in one end-of-band run), and libjpeg, after a warning about the bogus
// progression, decodes every one, each a pass over all the image's blocks.
std::string jpeg_with_repeated_scans(int side, int repeats) {
  jpeg_compress_struct cinfo{};
  jpeg_error_mgr err{};
  cinfo.err = jpeg_std_error(&err);
  jpeg_create_compress(&cinfo);
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&cinfo, &buffer, &size);
  cinfo.image_width = cinfo.image_height = static_cast<JDIMENSION>(side);
  cinfo.input_components = 1;
  cinfo.in_color_space = JCS_GRAYSCALE;
  jpeg_set_defaults(&cinfo);
  jpeg_simple_progression(&cinfo);
  jpeg_start_compress(&cinfo, TRUE);
  std::vector<unsigned char> row(static_cast<std::size_t>(side));
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) row[x] = 128;
    JSAMPROW rows[] = {row.data()};
    jpeg_write_scanlines(&cinfo, rows, 1);
  }
  jpeg_finish_compress(&cinfo);
  std::string bytes(reinterpret_cast<char*>(buffer), size);
  std::free(buffer);
  jpeg_destroy_compress(&cinfo);
  // The last scan: from the last SOS marker to the EOI marker at the end.
  const std::size_t last_scan = bytes.rfind("\xFF\xDA");
  const std::string scan = bytes.substr(last_scan, bytes.size() - 2 - last_scan);
  std::string out = bytes.substr(0, bytes.size() - 2);
  for (int i = 0; i < repeats; ++i) out += scan;
  return out + "\xFF\xD9";
}

TEST(HostileImage, AProgressiveJpegOfThousandsOfScansIsRefusedWithinSeconds) {
  const std::string bomb = jpeg_with_repeated_scans(4096, 20000);
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(bomb.data()), bomb.size());
  const auto start = std::chrono::steady_clock::now();
  const std::string message = error_of([&] { decode_image(bytes, "bomb.jpg"); });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(contains(message, "bomb.jpg: ")) << message;
  EXPECT_TRUE(contains(message, "scans")) << message;
  EXPECT_LT(seconds, 10.0);  // 141 s before the limit; well under 1 s after, ten times that under sanitizers
  std::printf("a %zu kB JPEG of 4096x4096 pixels and 20000 scans: refused after %.2f s\n", bomb.size() / 1000, seconds);
  // An ordinary progressive JPEG still decodes.
  const std::string plain = jpeg_with_repeated_scans(256, 0);
  EXPECT_EQ(decode_image({reinterpret_cast<const std::uint8_t*>(plain.data()), plain.size()}, "plain.jpg").width, 256);
}

}  // namespace
}  // namespace fmloc
