#include "map/map_store.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sqlite3.h>
#include <pwd.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "fmloc/core.hpp"
#include "io/json.hpp"
#include "io/text.hpp"
#include "io/regular_file.hpp"
#include "map/sqlite.hpp"

namespace fmloc {

namespace {

using sqlite::Database;
using sqlite::Statement;
using sqlite::Transaction;

// PRAGMA application_id: marks the SQLite file as an fmloc map ("FMLO").
constexpr std::int64_t kApplicationId = 0x464D4C4F;
// PRAGMA user_version: the layout below. A change to it increments the version, and an fmloc that
// knows an older one refuses the file instead of misreading it.
// Version 2 added local_features; a version-1 map opened for writing gets the table. Version 3
// added the NetVLAD tables; a map gets them, and version 3, when NetVLAD descriptors are first
// stored, so that a map built without them stays one an fmloc of version 2 reads. Version 4 added
// the derived table, which a map gets, with the NetVLAD tables, when derived data is first stored.
constexpr std::int64_t kFormatVersion = 4;
constexpr std::int64_t kCreatedVersion = 2;

// A frame's local features (features/local_features.hpp), by frame name, with the identity of the
// extractor that made them.
#define LOCAL_FEATURES_TABLE \
  "CREATE TABLE local_features (name TEXT PRIMARY KEY NOT NULL, extractor TEXT NOT NULL, features BLOB NOT NULL);"

// Float vectors are little-endian float32 blobs; string lists (room candidates, the room
// vocabulary) are JSON arrays. A frame's pose columns are all NULL or all set, and so are its four
// description columns. Positions count from 0 without gaps.
constexpr const char* kSchema = R"sql(
CREATE TABLE settings (key TEXT PRIMARY KEY NOT NULL, value NOT NULL);
CREATE TABLE labels (position INTEGER PRIMARY KEY, text TEXT NOT NULL UNIQUE, embedding BLOB NOT NULL);
CREATE TABLE frames (
  position INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, path TEXT NOT NULL, sha256 TEXT NOT NULL,
  tx REAL, ty REAL, tz REAL, qx REAL, qy REAL, qz REAL, qw REAL, true_room TEXT,
  image_embedding BLOB, cosines BLOB, room TEXT, room_candidates TEXT);
CREATE TABLE room_labels (text TEXT PRIMARY KEY NOT NULL, embedding BLOB NOT NULL);
CREATE TABLE answers (key TEXT PRIMARY KEY NOT NULL, answer TEXT NOT NULL);
)sql" LOCAL_FEATURES_TABLE;

// A frame's NetVLAD descriptor, and apart from it its patch descriptors (megabytes per frame), so
// that neither opening a map nor its integrity check reads them: each frame's are read when
// matching needs them, and checked then. The model is that of the settings' netvlad_* keys.
constexpr const char* kNetVladSchema =
    "CREATE TABLE netvlad (name TEXT PRIMARY KEY NOT NULL, model TEXT NOT NULL, global BLOB NOT NULL);"
    "CREATE TABLE netvlad_patches (name TEXT PRIMARY KEY NOT NULL, patches BLOB NOT NULL);";

// What is computed from the frames and kept so that opening the map need not compute it (a search
// index, the sequence filter's transitions), under a key naming what and with which parameters, in
// parts of at most kDerivedPart bytes (an SQLite blob holds at most 1 GB).
constexpr const char* kDerivedSchema =
    "CREATE TABLE derived (key TEXT NOT NULL, part INTEGER NOT NULL, data BLOB NOT NULL, PRIMARY KEY (key, part));";
constexpr std::size_t kDerivedPart = std::size_t{1} << 28;

static_assert(std::endian::native == std::endian::little, "float blobs are written in memory order");

std::span<const std::byte> float_bytes(std::span<const float> values) { return std::as_bytes(values); }

std::vector<float> floats_of(const Database& db, std::span<const std::byte> blob, std::string_view what) {
  if (blob.size() % sizeof(float) != 0) {
    throw db.error(fmt::format("{} is {} bytes, not a whole number of float32 values", what, blob.size()));
  }
  std::vector<float> values(blob.size() / sizeof(float));
  if (!blob.empty()) std::memcpy(values.data(), blob.data(), blob.size());
  return values;
}

// what: "frame 'a.png': image embedding", "label 'chair': embedding".
void check_embedding_size(const Database& db, std::string_view what, std::size_t size, int embedding_dim) {
  if (size != static_cast<std::size_t>(embedding_dim)) {
    throw db.error(fmt::format("{} holds {} values, the map's embedding_dim is {}", what, size, embedding_dim));
  }
}

void check_cosine_count(const Database& db, std::string_view frame, std::size_t size, std::int64_t label_count) {
  if (size != static_cast<std::size_t>(label_count)) {
    throw db.error(fmt::format("{}: cosines hold {} values, the map has {} labels", frame, size, label_count));
  }
}

std::string json_list(const Database& db, std::string_view what, const std::vector<std::string>& items) {
  try {
    return nlohmann::json(items).dump();
  } catch (const nlohmann::json::exception&) {
    throw db.error(fmt::format("{}: a string is not valid UTF-8", what));
  }
}

template <typename T = std::string>
std::vector<T> parse_json_list(const Database& db, std::string_view what, const std::string& text) {
  try {
    return parse_json(text, std::string(what)).get<std::vector<T>>();
  } catch (const nlohmann::json::exception&) {
  } catch (const Error&) {
  }
  throw db.error(fmt::format("{} are not a JSON list of {}", what, std::is_same_v<T, std::string> ? "strings" : "integers"));
}

std::int64_t query_int(const Database& db, const char* sql) {
  Statement statement(db, sql);
  if (!statement.step()) throw db.error(fmt::format("no result for {}", sql));
  return statement.column_int(0);
}

std::int64_t label_count(const Database& db) { return query_int(db, "SELECT count(*) FROM labels"); }
std::int64_t frame_count(const Database& db) { return query_int(db, "SELECT count(*) FROM frames"); }

std::string collapse_whitespace(std::string_view sql) {
  std::string out;
  for (const char c : sql) {
    const bool space = c == ' ' || c == '\n' || c == '\t' || c == '\r';
    if (space && (out.empty() || out.back() == ' ')) continue;
    out += space ? ' ' : c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// The file's schema must be exactly the one a map of its version has: its tables as fmloc creates
// them and their automatic indexes, nothing else (no view, trigger or table of someone else's).
// The tables of a map of this version: table -> its CREATE statement, whitespace collapsed.
std::map<std::string, std::string> expected_tables(std::int64_t version) {
  std::map<std::string, std::string> expected;
  const std::string all =
      std::string(kSchema) + (version >= 3 ? kNetVladSchema : "") + (version >= 4 ? kDerivedSchema : "");
  std::string_view schema = all;
  while (!schema.empty()) {
    const std::size_t end = schema.find(';');
    const std::string statement = collapse_whitespace(schema.substr(0, end));
    if (!statement.empty()) {
      const std::size_t name_start = statement.find("TABLE ") + 6;
      const std::string table = statement.substr(name_start, statement.find(' ', name_start) - name_start);
      if (table != "local_features" || version >= 2) expected.emplace(table, statement);
    }
    schema.remove_prefix(end == std::string_view::npos ? schema.size() : end + 1);
  }
  return expected;
}

void check_schema_is_ours(const Database& db, std::int64_t version) {
  const std::map<std::string, std::string> expected = expected_tables(version);
  Statement select(db, "SELECT type, name, tbl_name, sql FROM sqlite_master");
  std::size_t tables = 0;
  while (select.step()) {
    const std::string type = select.column_text(0), name = select.column_text(1), table = select.column_text(2);
    const auto ours = expected.find(table);
    const bool ok = ours != expected.end() &&
                    (type == "table" ? name == table && !select.is_null(3) &&
                                           collapse_whitespace(select.column_text(3)) == ours->second
                                     : type == "index" && select.is_null(3) && name.starts_with("sqlite_autoindex_" + table));
    if (!ok) throw db.error(fmt::format("not an fmloc map: its schema has a {} '{}' a map does not have", type, name));
    tables += type == "table";
  }
  if (tables != expected.size())
    throw db.error(fmt::format("not an fmloc map: {} of the {} tables of a map", tables, expected.size()));
}

// Positions count from 0 without gaps: with the position as primary key, n rows whose smallest
// position is 0 and largest n - 1 are exactly 0..n-1.
void check_positions(const Database& db, const char* table) {
  Statement select(db, fmt::format("SELECT count(*), min(position), max(position) FROM {}", table));
  select.step();
  const std::int64_t count = select.column_int(0);
  if (count > 0 && (select.column_int(1) != 0 || select.column_int(2) != count - 1))
    throw db.error(fmt::format("the {} table's positions are not 0..{} (they run from {} to {})", table, count - 1,
                               select.column_int(1), select.column_int(2)));
}

// Every page and index of a table as SQLite wrote them. Reads notice a damaged page only where
// they touch it, and never an index that disagrees with its table: a lookup would miss a row the
// table has (an answer the cache holds but cannot find; found by fuzz/map_store_fuzz.cpp).
// table: a table's name, or "1" for the whole file.
void check_table(const Database& db, std::string_view table) {
  Statement check(db, fmt::format("PRAGMA integrity_check({})", table));
  if (check.step() && check.column_text(0) != "ok")
    throw db.error(fmt::format("the map is damaged ({}); rebuild it or use a copy", printable(check.column_text(0))));
}

// The tables a reader checks on open: the small ones. A writer checks every table but the patch
// descriptors (gigabytes; a damaged one fails when it is read), reading the whole file once, so
// that it never adds to a damaged map. A reader does not read the file an extra time: the frames
// table is checked while frames() reads it (check_frame_index), the local features and NetVLAD
// descriptors when local_features() and netvlad_descriptors() read them all, and a damaged page
// fails the read that touches it.
const char* const kCheckedOnOpen[] = {"settings", "labels", "room_labels", "answers"};

void check_integrity(const Database& db, std::int64_t version, bool writable) {
  if (!writable) {
    for (const char* table : kCheckedOnOpen) check_table(db, table);
  } else if (version < 3) {
    check_table(db, "1");  // integrity_check(1): the whole file, up to its first problem
  } else {
    for (const auto& [table, statement] : expected_tables(version))
      if (table != "netvlad_patches") check_table(db, table);
  }
}

bool has_netvlad_tables(const Database& db) {
  return query_int(db, "SELECT count(*) FROM sqlite_master WHERE name = 'netvlad'") == 1;
}

bool has_derived_table(const Database& db) {
  return query_int(db, "SELECT count(*) FROM sqlite_master WHERE name = 'derived'") == 1;
}

// Gives a map the tables of `version` it lacks, and that version where its own is older.
void raise_version(Database& db, std::int64_t version) {
  if (version >= 3 && !has_netvlad_tables(db)) db.exec(kNetVladSchema);
  if (version >= 4 && !has_derived_table(db)) db.exec(kDerivedSchema);
  if (query_int(db, "PRAGMA user_version") < version) db.exec(fmt::format("PRAGMA user_version = {};", version).c_str());
}

// Derived data never outlives a change of what it was computed from: a write of frames, labels,
// descriptions or NetVLAD descriptors deletes all of it, so what a reader finds is current.
void forget_derived(Database& db) {
  if (has_derived_table(db)) db.exec("DELETE FROM derived;");
}

// Makes sure the file is an fmloc map of a version this code reads; in a writable file that is
// still empty (just created), creates the schema.
void check_or_create_schema(Database& db, bool writable) {
  Transaction transaction(db, writable ? Transaction::Kind::Write : Transaction::Kind::Read);
  const std::int64_t application_id = query_int(db, "PRAGMA application_id");
  const std::int64_t version = query_int(db, "PRAGMA user_version");
  if (application_id == 0 && version == 0 && query_int(db, "SELECT count(*) FROM sqlite_master") == 0) {
    if (!writable) throw db.error("an empty database, not an fmloc map");
    db.exec(kSchema);
    db.exec(
        fmt::format("PRAGMA application_id = {}; PRAGMA user_version = {};", kApplicationId, kCreatedVersion).c_str());
  } else if (application_id != kApplicationId) {
    throw db.error(fmt::format("an SQLite database but not an fmloc map (application_id {:#x})", application_id));
  } else if (version > kFormatVersion) {
    throw db.error(fmt::format("map format version {} is newer than this fmloc reads ({})", version, kFormatVersion));
  } else if (version < 1) {
    throw db.error(fmt::format("map format version {} is not valid", version));
  } else {
    check_schema_is_ours(db, version);
    check_integrity(db, version, writable);
    if (version == 1 && writable) {  // only a build migrates a map: a reader never writes
      db.exec(LOCAL_FEATURES_TABLE);
      db.exec("PRAGMA user_version = 2;");
    }
  }
  check_positions(db, "frames");
  check_positions(db, "labels");
  transaction.commit();
}

// The settings table holds one row per MapSettings field.
std::optional<MapSettings> read_settings(const Database& db) {
  struct Value {
    int type;
    std::string text;
    double real;
    std::int64_t integer;
  };
  std::map<std::string, Value> values;
  {
    Statement select(db, "SELECT key, value FROM settings");
    while (select.step()) {
      values[select.column_text(0)] = {select.column_type(1), select.column_text(1), select.column_double(1),
                                       select.column_int(1)};
    }
  }
  if (values.empty()) return std::nullopt;

  auto find = [&](const char* key) -> const Value& {
    auto it = values.find(key);
    if (it == values.end()) throw db.error(fmt::format("setting '{}' is missing", key));
    return it->second;
  };
  auto text = [&](const char* key) {
    const Value& value = find(key);
    if (value.type != SQLITE_TEXT) throw db.error(fmt::format("setting '{}' is not text", key));
    return value.text;
  };
  auto real = [&](const char* key) {
    const Value& value = find(key);
    if (value.type != SQLITE_FLOAT && value.type != SQLITE_INTEGER) {
      throw db.error(fmt::format("setting '{}' is not a number", key));
    }
    return value.real;
  };
  auto integer = [&](const char* key) {
    const Value& value = find(key);
    if (value.type != SQLITE_INTEGER || value.integer != static_cast<int>(value.integer)) {
      throw db.error(fmt::format("setting '{}' is not an integer", key));
    }
    return static_cast<int>(value.integer);
  };

  MapSettings settings;
  settings.encoder_identity = text("encoder_identity");
  settings.model_source = text("model_source");
  if (values.contains("precision")) {
    const std::optional<Precision> precision = precision_from_name(text("precision"));
    if (!precision) throw db.error(fmt::format("setting 'precision' is '{}', not fp32 or bf16", text("precision")));
    settings.precision = *precision;
  }
  settings.logit_scale_exp = static_cast<float>(real("logit_scale_exp"));
  settings.embedding_dim = integer("embedding_dim");
  settings.prompt_template = text("prompt_template");
  settings.room_prompt_template = text("room_prompt_template");
  settings.room_proposer = text("room_proposer");
  settings.room_proposer_options = text("room_proposer_options");
  settings.room_vocabulary = parse_json_list(db, "setting 'room_vocabulary'", text("room_vocabulary"));
  settings.room_embedding_source = text("room_embedding_source");
  settings.room_embedding_options = text("room_embedding_options");
  settings.top_k = integer("top_k");
  settings.room_candidates = integer("room_candidates");
  settings.theta = real("theta");
  if (values.contains("shard")) {
    MapShard shard;
    const std::string text_of_shard = text("shard");
    char slash = 0;
    if (std::sscanf(text_of_shard.c_str(), "%d%c%d", &shard.index, &slash, &shard.count) != 3 || slash != '/' ||
        shard.count < 1 || shard.index < 0 || shard.index >= shard.count || fmt::format("{}/{}", shard.index, shard.count) != text_of_shard)
      throw db.error(fmt::format("setting 'shard' is '{}', not K/N with 0 <= K < N", printable(text_of_shard)));
    shard.frame_list_sha256 = text("shard_frame_list_sha256");
    shard.sequence_frames = integer("shard_sequence_frames");
    shard.sequence_options = text("shard_sequence_options");
    shard.positions = parse_json_list<int>(db, "setting 'shard_positions'", text("shard_positions"));
    for (std::size_t i = 0; i < shard.positions.size(); ++i)
      if (shard.positions[i] < 0 || shard.positions[i] >= shard.sequence_frames ||
          (i > 0 && shard.positions[i] <= shard.positions[i - 1]))
        throw db.error(fmt::format("setting 'shard_positions': entry {} ({}) is not ascending within 0..{}", i,
                                   shard.positions[i], shard.sequence_frames - 1));
    settings.shard = std::move(shard);
  }
  if (settings.embedding_dim <= 0) throw db.error(fmt::format("setting 'embedding_dim' is {}", settings.embedding_dim));
  return settings;
}

void write_settings(Database& db, const MapSettings& settings) {
  // SQLite stores a NaN as NULL, so it would not come back.
  if (std::isnan(settings.logit_scale_exp) || std::isnan(settings.theta)) {
    throw db.error("cannot store settings with a NaN logit_scale_exp or theta");
  }
  if (settings.embedding_dim <= 0) {
    throw db.error(fmt::format("cannot store settings with embedding_dim {}", settings.embedding_dim));
  }
  Statement insert(db, "INSERT INTO settings (key, value) VALUES (?1, ?2)");
  auto text = [&](const char* key, std::string_view value) { insert.bind_text(1, key).bind_text(2, value).run(); };
  auto real = [&](const char* key, double value) { insert.bind_text(1, key).bind_double(2, value).run(); };
  auto integer = [&](const char* key, int value) { insert.bind_text(1, key).bind_int(2, value).run(); };
  text("encoder_identity", settings.encoder_identity);
  text("model_source", settings.model_source);
  // Absent means fp32, so fp32 maps stay as they were before precision was recorded.
  if (settings.precision != Precision::Fp32) text("precision", precision_name(settings.precision));
  real("logit_scale_exp", settings.logit_scale_exp);
  integer("embedding_dim", settings.embedding_dim);
  text("prompt_template", settings.prompt_template);
  text("room_prompt_template", settings.room_prompt_template);
  text("room_proposer", settings.room_proposer);
  text("room_proposer_options", settings.room_proposer_options);
  text("room_vocabulary", json_list(db, "setting 'room_vocabulary'", settings.room_vocabulary));
  text("room_embedding_source", settings.room_embedding_source);
  text("room_embedding_options", settings.room_embedding_options);
  integer("top_k", settings.top_k);
  integer("room_candidates", settings.room_candidates);
  real("theta", settings.theta);
  if (const std::optional<MapShard>& shard = settings.shard) {  // only in map parts, so other maps stay as they were
    text("shard", fmt::format("{}/{}", shard->index, shard->count));
    text("shard_frame_list_sha256", shard->frame_list_sha256);
    integer("shard_sequence_frames", shard->sequence_frames);
    text("shard_sequence_options", shard->sequence_options);
    text("shard_positions", nlohmann::json(shard->positions).dump());
  }
}

MapSettings require_settings(const Database& db, std::string_view action) {
  std::optional<MapSettings> settings = read_settings(db);
  if (!settings) throw db.error(fmt::format("cannot {}: the map was never started (it has no settings)", action));
  return *settings;
}

std::vector<MapLabel> read_labels(const Database& db, const char* sql, std::string_view kind) {
  const std::optional<MapSettings> settings = read_settings(db);
  std::vector<MapLabel> labels;
  Statement select(db, sql);
  while (select.step()) {
    MapLabel label;
    label.text = select.column_text(0);
    if (!settings) throw db.error(fmt::format("{} '{}' is stored, but the map has no settings", kind, label.text));
    const std::string what = fmt::format("{} '{}': embedding", kind, label.text);
    label.embedding = floats_of(db, select.column_blob(1), what);
    check_embedding_size(db, what, label.embedding.size(), settings->embedding_dim);
    labels.push_back(std::move(label));
  }
  return labels;
}

// Whether the row's pose and true_room columns, from `column` on, are the frame's.
bool same_place(const Statement& row, int column, const MapFrame& frame) {
  if (row.is_null(column) != !frame.pose) return false;
  for (int i = 0; frame.pose && i < 7; ++i)
    if (row.column_double(column + i) != (i < 3 ? frame.pose->t[i] : frame.pose->q[i - 3])) return false;
  const int room = column + 7;
  return row.is_null(room) ? !frame.true_room : frame.true_room && row.column_text(room) == *frame.true_room;
}

bool has_nan(const Pose& pose) {
  auto nan = [](double v) { return std::isnan(v); };
  return std::ranges::any_of(pose.t, nan) || std::ranges::any_of(pose.q, nan);
}

std::string frame_what(const std::string& name) { return fmt::format("frame '{}'", name); }

// Binds ?1 position, ?2..?8 the pose, ?9 true_room, ?10 name.
void bind_frame(Statement& statement, int position, const MapFrame& frame) {
  statement.bind_int(1, position);
  for (int i = 0; i < 7; ++i) {
    if (frame.pose) {
      statement.bind_double(2 + i, i < 3 ? frame.pose->t[i] : frame.pose->q[i - 3]);
    } else {
      statement.bind_null(2 + i);
    }
  }
  if (frame.true_room) {
    statement.bind_text(9, *frame.true_room);
  } else {
    statement.bind_null(9);
  }
  statement.bind_text(10, frame.name);
}

}  // namespace

namespace {

// The process id a writer noted in its lock file, "unknown" when there is none.
std::string lock_holder(int fd) {
  char holder[32] = {};
  const ssize_t n = ::pread(fd, holder, sizeof holder - 1, 0);
  std::string pid(holder, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
  return pid.empty() ? "unknown" : pid;
}

// Why a lock file this process cannot open for writing is in the way: whose it is and whether a
// process holds it (a read-only descriptor can still ask flock), so that the user knows whom to ask
// or that it is stale and may go.
std::string lock_owner_text(const std::filesystem::path& lock) {
  struct stat st {};
  if (::lstat(lock.c_str(), &st) != 0) return "";
  std::string owner = fmt::format("uid {}", st.st_uid);
  std::vector<char> buffer(16384);
  struct passwd entry {};
  struct passwd* found = nullptr;
  if (::getpwuid_r(st.st_uid, &entry, buffer.data(), buffer.size(), &found) == 0 && found)
    owner += fmt::format(" ({})", printable(found->pw_name));
  std::string held = "whether a process holds it is unknown (it cannot be read either)";
  const int fd = ::open(lock.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd >= 0) {
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
      held = fmt::format("process {} holds it: another fmloc is writing this map; wait for it to finish",
                         printable(lock_holder(fd)));
    } else {
      held = "no process holds it: it is stale, left by a writer that ended; its owner may remove it";
    }
    ::close(fd);  // drops the lock this test may have taken
  }
  return fmt::format("; the lock file belongs to {} and {}", owner, held);
}

}  // namespace

// The lock file exists only while a writer holds it: the holder removes it before it lets go,
// and a newcomer that locked a file already removed (it opened the file just before) tries again.
MapWriterLock::MapWriterLock(const std::filesystem::path& map) : map_(map), path_(map.string() + ".lock") {
  for (int attempt = 0; fd_ < 0; ++attempt) {
    // 0666: the umask decides who else may take the lock, as for the map beside it.
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0666);
    if (fd < 0) {
      const int err = errno;
      throw Error(fmt::format("{}: cannot open the map's lock file {}: {}{}", map.string(), path_.string(),
                              std::strerror(err), lock_owner_text(path_)));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const std::string pid = lock_holder(fd);
      ::close(fd);
      throw Error(fmt::format("{}: another fmloc is writing this map (process {}, lock {}); wait for it to finish",
                              map.string(), pid, path_.string()));
    }
    struct stat locked {}, named {};
    if (::fstat(fd, &locked) == 0 && ::stat(path_.c_str(), &named) == 0 && locked.st_dev == named.st_dev &&
        locked.st_ino == named.st_ino) {
      fd_ = fd;
    } else {
      ::close(fd);
      if (attempt == 8)
        throw Error(fmt::format("{}: the map's lock file {} keeps being replaced", map.string(), path_.string()));
    }
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The lock holds without the note; only another writer's message loses the process id.
  }
}

MapWriterLock::MapWriterLock(MapWriterLock&& other) noexcept
    : map_(std::move(other.map_)), path_(std::move(other.path_)), fd_(std::exchange(other.fd_, -1)) {}

MapWriterLock::~MapWriterLock() {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());
  ::close(fd_);
}

struct MapStore::Impl {
  Impl(Database db, Mode mode, std::optional<MapWriterLock> writer)
      : db(std::move(db)), mode(mode), writer(std::move(writer)) {}

  // Serializes the calls, so that a read of several statements sees one state and a store can be
  // shared between threads.
  std::unique_lock<std::mutex> lock() const { return std::unique_lock<std::mutex>(mutex); }
  void require_writable(std::string_view action) const {
    if (mode == Mode::ReadOnly) throw db.error(fmt::format("cannot {}: the map was opened read-only", action));
  }

  // Writes name the frames by position; each is checked against the frame this store last read
  // or synced at that position (name and content hash), so that a write never lands on another
  // frame.
  void remember(std::vector<std::pair<std::string, std::string>> frames) const {
    seen = std::move(frames);
    seen_any = true;
  }
  // The frame this store last read or synced at the position (before any, the map's now).
  const std::pair<std::string, std::string>& seen_at(std::int64_t position, std::string_view what) const {
    if (!seen_any) {
      std::vector<std::pair<std::string, std::string>> now;
      Statement select(db, "SELECT name, sha256 FROM frames ORDER BY position");
      while (select.step()) now.emplace_back(select.column_text(0), select.column_text(1));
      remember(std::move(now));
    }
    if (position < 0 || position >= static_cast<std::int64_t>(seen.size()))
      throw db.error(fmt::format("cannot store {} for frame {}: the map has {} frames", what, position, seen.size()));
    return seen[static_cast<std::size_t>(position)];
  }
  // After an UPDATE of the frame at a position with the name and hash seen there.
  void require_one_change(std::int64_t position, std::string_view what) const {
    if (db.changes() != 1)
      throw db.error(fmt::format("cannot store {} for frame '{}': the map no longer holds it with the image it had "
                                 "(did another program change the map?)",
                                 what, seen[static_cast<std::size_t>(position)].first));
  }

  Database db;
  Mode mode;
  std::optional<MapWriterLock> writer;  // held by a ReadWrite store
  mutable std::mutex mutex;
  mutable std::vector<std::pair<std::string, std::string>> seen;  // by position: name, sha256
  mutable bool seen_any = false;
};

MapStore::MapStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MapStore::~MapStore() = default;
MapStore::MapStore(MapStore&&) noexcept = default;
MapStore& MapStore::operator=(MapStore&&) noexcept = default;

namespace {

// Refuses a truncated map, and a map in WAL mode or with a non-empty -wal file beside it, before
// SQLite opens it: a reader of a WAL map creates MAP-wal and MAP-shm beside it (opening would
// write), and fails in a folder it may not write. Also a FIFO or a device named as the map is refused here, not waited on.
void refuse_truncated_or_wal(const std::filesystem::path& file) {
  std::uint64_t size = 0;
  const int fd = open_regular_file(file, size);
  unsigned char header[100] = {};
  const ssize_t n = ::pread(fd, header, sizeof header, 0);
  ::close(fd);
  // Bytes 28..31: the pages of the file, valid when bytes 92..95 repeat the change counter (24..27);
  // bytes 16 and 17 the page size (1 for 65536). A file cut short, by a copy that did not finish, say.
  const auto u32 = [&](int at) {
    return std::uint64_t{header[at]} << 24 | std::uint64_t{header[at + 1]} << 16 |
           std::uint64_t{header[at + 2]} << 8 | header[at + 3];
  };
  const std::uint64_t page_size = std::uint64_t{header[16]} << 8 | header[17];
  const std::uint64_t expected = (page_size == 1 ? 65536 : page_size) * u32(28);
  if (n == static_cast<ssize_t>(sizeof header) && std::memcmp(header, "SQLite format 3", 16) == 0 &&
      u32(92) == u32(24) && size < expected)
    throw Error(fmt::format("{}: the map is truncated: it has {} bytes, its header says {}; rebuild it or use a copy",
                            file.string(), size, expected));
  const std::string convert =
      fmt::format("convert it with: sqlite3 {} 'PRAGMA journal_mode=DELETE'", shell_word(file.string()));
  // Bytes 18 and 19 of an SQLite file: its write and read format versions, 2 for WAL.
  if (n == static_cast<ssize_t>(sizeof header) && std::memcmp(header, "SQLite format 3", 16) == 0 &&
      (header[18] == 2 || header[19] == 2))
    throw Error(fmt::format("{}: the map is in WAL mode, which fmloc does not open (a reader would write files "
                            "beside it); {}",
                            file.string(), convert));
  std::error_code ec;
  const std::filesystem::path wal = file.string() + "-wal";
  if (const std::uintmax_t wal_size = std::filesystem::file_size(wal, ec); !ec && wal_size > 0)
    throw Error(fmt::format("{}: {} beside it holds writes of a WAL-mode database, which fmloc does not open; {}",
                            file.string(), wal.string(), convert));
}

}  // namespace

MapStore MapStore::open(const std::filesystem::path& file, Mode mode) {
  if (mode == Mode::ReadWrite) return open(MapWriterLock(file));
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw Error(fmt::format("{}: no such map file", file.string()));
  refuse_truncated_or_wal(file);
  // The store's own mutex already serializes calls; FULLMUTEX keeps the connection safe regardless.
  Database db(file, SQLITE_OPEN_FULLMUTEX | SQLITE_OPEN_READONLY);
  check_or_create_schema(db, false);
  return MapStore(std::make_unique<Impl>(std::move(db), mode, std::nullopt));
}

MapStore MapStore::open(MapWriterLock writer) {
  std::error_code ec;
  if (std::filesystem::exists(writer.map(), ec)) refuse_truncated_or_wal(writer.map());
  Database db(writer.map(), SQLITE_OPEN_FULLMUTEX | SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  db.exec("PRAGMA synchronous = FULL");  // a commit is on disk before it returns
  check_or_create_schema(db, true);
  return MapStore(std::make_unique<Impl>(std::move(db), Mode::ReadWrite, std::move(writer)));
}

const std::filesystem::path& MapStore::file() const { return impl_->db.file(); }

std::optional<MapSettings> MapStore::settings() const {
  auto lock = impl_->lock();
  return read_settings(impl_->db);
}

void MapStore::reset(const MapSettings& settings, std::span<const MapLabel> labels) {
  auto lock = impl_->lock();
  impl_->require_writable("reset the map");
  Database& db = impl_->db;
  std::unordered_set<std::string_view> texts;
  for (const MapLabel& label : labels) {
    if (!texts.insert(label.text).second) throw db.error(fmt::format("label '{}' is given twice", label.text));
    check_embedding_size(db, fmt::format("label '{}': embedding", label.text), label.embedding.size(),
                         settings.embedding_dim);
  }
  Transaction transaction(db, Transaction::Kind::Write);
  db.exec(
      "DELETE FROM frames; DELETE FROM labels; DELETE FROM room_labels; DELETE FROM answers; DELETE FROM settings; "
      "DELETE FROM local_features;");
  if (has_netvlad_tables(db)) db.exec("DELETE FROM netvlad; DELETE FROM netvlad_patches;");
  forget_derived(db);
  write_settings(db, settings);
  Statement insert(db, "INSERT INTO labels (position, text, embedding) VALUES (?1, ?2, ?3)");
  for (std::size_t i = 0; i < labels.size(); ++i) {
    insert.bind_int(1, static_cast<std::int64_t>(i))
        .bind_text(2, labels[i].text)
        .bind_blob(3, float_bytes(labels[i].embedding));
    insert.run();
  }
  transaction.commit();
}

std::vector<MapLabel> MapStore::labels() const {
  auto lock = impl_->lock();
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  std::vector<MapLabel> labels =
      read_labels(impl_->db, "SELECT text, embedding FROM labels ORDER BY position", "label");
  transaction.commit();
  return labels;
}

void MapStore::append_labels(std::span<const MapLabel> labels, std::span<const std::vector<float>> new_cosines) {
  auto lock = impl_->lock();
  impl_->require_writable("append labels");
  Database& db = impl_->db;
  Transaction transaction(db, Transaction::Kind::Write);
  const MapSettings settings = require_settings(db, "append labels");
  const std::int64_t old_count = label_count(db);
  const std::int64_t frames = frame_count(db);
  if (new_cosines.size() != static_cast<std::size_t>(frames)) {
    throw db.error(
        fmt::format("cannot append labels: {} rows of new cosines for {} frames", new_cosines.size(), frames));
  }
  forget_derived(db);

  {
    Statement exists(db, "SELECT 1 FROM labels WHERE text = ?1");
    Statement insert(db, "INSERT INTO labels (position, text, embedding) VALUES (?1, ?2, ?3)");
    std::int64_t position = old_count;
    for (const MapLabel& label : labels) {
      check_embedding_size(db, fmt::format("label '{}': embedding", label.text), label.embedding.size(),
                           settings.embedding_dim);
      exists.bind_text(1, label.text);
      if (exists.step()) throw db.error(fmt::format("label '{}' is already in the map", label.text));
      exists.reset();
      insert.bind_int(1, position++).bind_text(2, label.text).bind_blob(3, float_bytes(label.embedding));
      insert.run();
    }
  }

  // The described frames' cosines, extended in memory first: no statement may read the table
  // while it is being updated.
  std::vector<std::pair<std::int64_t, std::vector<float>>> extended;
  {
    Statement select(db, "SELECT position, name, cosines FROM frames WHERE cosines IS NOT NULL ORDER BY position");
    while (select.step()) {
      const std::int64_t position = select.column_int(0);
      const std::string frame = frame_what(select.column_text(1));
      if (position < 0 || position >= frames) {
        throw db.error(fmt::format("{}: position {} is outside 0..{}", frame, position, frames - 1));
      }
      std::vector<float> cosines = floats_of(db, select.column_blob(2), frame + ": cosines");
      check_cosine_count(db, frame, cosines.size(), old_count);
      const std::vector<float>& row = new_cosines[static_cast<std::size_t>(position)];
      if (row.size() != labels.size()) {
        throw db.error(fmt::format("{}: {} new cosines for {} new labels", frame, row.size(), labels.size()));
      }
      cosines.insert(cosines.end(), row.begin(), row.end());
      extended.emplace_back(position, std::move(cosines));
    }
  }
  Statement update(db, "UPDATE frames SET cosines = ?1 WHERE position = ?2 AND name = ?3 AND sha256 = ?4");
  for (const auto& [position, cosines] : extended) {
    const auto& [name, sha256] = impl_->seen_at(position, "new cosines");
    update.bind_blob(1, float_bytes(cosines)).bind_int(2, position).bind_text(3, name).bind_text(4, sha256);
    update.run();
    impl_->require_one_change(position, "new cosines");
  }
  transaction.commit();
}

void MapStore::sync_frames(std::span<const MapFrame> frames) {
  auto lock = impl_->lock();
  impl_->require_writable("store frames");
  Database& db = impl_->db;
  std::unordered_map<std::string_view, const MapFrame*> wanted;
  for (const MapFrame& frame : frames) {
    if (!wanted.emplace(frame.name, &frame).second) {
      throw db.error(fmt::format("frame '{}' is given twice", frame.name));
    }
    // SQLite stores a NaN as NULL, so it would not come back.
    if (frame.pose && has_nan(*frame.pose)) {
      throw db.error(fmt::format("frame '{}': the pose has a NaN value", frame.name));
    }
  }

  Transaction transaction(db, Transaction::Kind::Write);
  // A stored frame survives when it is wanted with the same image; any other goes, with its description.
  std::vector<std::string> gone;
  std::unordered_set<std::string> kept;
  bool changed = false;  // any frame's position, pose or room
  {
    Statement select(db, "SELECT name, path, sha256, position, tx, ty, tz, qx, qy, qz, qw, true_room FROM frames");
    while (select.step()) {
      std::string name = select.column_text(0);
      auto it = wanted.find(name);
      if (it != wanted.end() && it->second->path == select.column_text(1) &&
          it->second->sha256 == select.column_text(2)) {
        const MapFrame& frame = *it->second;
        changed = changed || select.column_int(3) != &frame - frames.data() || !same_place(select, 4, frame);
        kept.insert(std::move(name));
      } else {
        gone.push_back(std::move(name));
      }
    }
  }
  if (changed || !gone.empty() || kept.size() != frames.size()) forget_derived(db);
  Statement remove(db, "DELETE FROM frames WHERE name = ?1");
  Statement remove_features(db, "DELETE FROM local_features WHERE name = ?1");
  for (const std::string& name : gone) {
    remove.bind_text(1, name);
    remove.run();
    remove_features.bind_text(1, name);
    remove_features.run();
  }
  if (has_netvlad_tables(db)) {
    Statement remove_global(db, "DELETE FROM netvlad WHERE name = ?1");
    Statement remove_patches(db, "DELETE FROM netvlad_patches WHERE name = ?1");
    for (const std::string& name : gone) {
      remove_global.bind_text(1, name).run();
      remove_patches.bind_text(1, name).run();
    }
  }
  // Moves the kept frames to negative positions, so that every new position is free.
  db.exec("UPDATE frames SET position = -1 - position");
  Statement update(db,
                   "UPDATE frames SET position = ?1, tx = ?2, ty = ?3, tz = ?4, qx = ?5, qy = ?6, qz = ?7, "
                   "qw = ?8, true_room = ?9 WHERE name = ?10");
  Statement insert(db,
                   "INSERT INTO frames (position, tx, ty, tz, qx, qy, qz, qw, true_room, name, path, sha256) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const MapFrame& frame = frames[i];
    if (kept.contains(frame.name)) {
      bind_frame(update, static_cast<int>(i), frame);
      update.run();
    } else {
      bind_frame(insert, static_cast<int>(i), frame);
      insert.bind_text(11, frame.path).bind_text(12, frame.sha256);
      insert.run();
    }
  }
  transaction.commit();
  std::vector<std::pair<std::string, std::string>> synced;
  for (const MapFrame& frame : frames) synced.emplace_back(frame.name, frame.sha256);
  impl_->remember(std::move(synced));
}

namespace {

// Copies a blob of exactly `count` float32 values into `out`; false for a blob of another size.
bool copy_floats(std::span<const std::byte> blob, std::size_t count, std::vector<float>& out) {
  if (blob.size() != count * sizeof(float)) return false;
  out.resize(count);
  if (count > 0) std::memcpy(out.data(), blob.data(), blob.size());
  return true;
}

// A JSON list of strings as put_descriptions writes them: without escapes or non-ASCII characters
// it is parsed here (a million frames' candidates take seconds through the JSON parser), any
// other by parse_json_list.
std::vector<std::string> parse_room_candidates(const Database& db, const std::string& text,
                                               const std::function<std::string()>& what) {
  std::vector<std::string> out;
  std::size_t at = 1;
  bool plain = text.size() >= 2 && text.front() == '[' && text.back() == ']';
  while (plain && at + 1 < text.size()) {
    const std::size_t close = text[at] == '"' ? text.find('"', at + 1) : std::string::npos;
    plain = close != std::string::npos && close + 1 < text.size() &&
            (text[close + 1] == ',' ? close + 2 < text.size() - 1 : close + 2 == text.size()) &&
            std::all_of(text.begin() + static_cast<std::ptrdiff_t>(at) + 1, text.begin() + static_cast<std::ptrdiff_t>(close),
                        [](char c) { return c >= 0x20 && c < 0x7f && c != '\\'; });
    if (plain) out.emplace_back(text, at + 1, close - at - 1);
    at = close + 2;
  }
  return plain ? out : parse_json_list(db, what() + ": room candidates", text);
}

// The frames table's name index must hold exactly the table's names, each at its row: checked
// here, where the table's names are in memory, by a scan of the index alone (a fraction of the
// table), instead of PRAGMA integrity_check reading the table a second time.
void check_frame_index(const Database& db, const std::vector<StoredFrame>& frames) {
  Statement select(db, "SELECT position, name FROM frames INDEXED BY sqlite_autoindex_frames_1 ORDER BY name");
  std::size_t entries = 0;
  std::string previous, name;
  while (select.step()) {
    const std::int64_t position = select.column_int(0);
    name = select.column_text(1);
    if (position < 0 || position >= static_cast<std::int64_t>(frames.size()) ||
        frames[static_cast<std::size_t>(position)].frame.name != name || (entries > 0 && name <= previous))
      throw db.error(fmt::format("the map is damaged (index sqlite_autoindex_frames_1 disagrees with the frames table "
                                 "at '{}'); rebuild it or use a copy",
                                 printable(name)));
    std::swap(previous, name);
    ++entries;
  }
  if (entries != frames.size())
    throw db.error(fmt::format("the map is damaged (index sqlite_autoindex_frames_1 holds {} of the {} frames); "
                               "rebuild it or use a copy",
                               entries, frames.size()));
}

}  // namespace

std::vector<StoredFrame> MapStore::frames() const {
  auto lock = impl_->lock();
  const Database& db = impl_->db;
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  const std::optional<MapSettings> settings = read_settings(db);
  const std::int64_t labels = label_count(db);
  std::vector<StoredFrame> frames;
  frames.reserve(static_cast<std::size_t>(frame_count(db)));
  Statement select(db,
                   "SELECT name, path, sha256, tx, ty, tz, qx, qy, qz, qw, true_room, "
                   "image_embedding, cosines, room, room_candidates FROM frames ORDER BY position");
  while (select.step()) {
    StoredFrame& stored = frames.emplace_back();
    MapFrame& frame = stored.frame;
    frame.name = select.column_text(0);
    frame.path = select.column_text(1);
    frame.sha256 = select.column_text(2);
    // Messages are made only for an error: a million frames' would take seconds.
    const auto what = [&] { return frame_what(frame.name); };

    int pose_nulls = 0;
    for (int c = 3; c < 10; ++c) pose_nulls += select.is_null(c);
    if (pose_nulls == 0) {
      frame.pose =
          Pose{{select.column_double(3), select.column_double(4), select.column_double(5)},
               {select.column_double(6), select.column_double(7), select.column_double(8), select.column_double(9)}};
    } else if (pose_nulls != 7) {
      throw db.error(fmt::format("{}: the pose is incomplete", what()));
    }
    if (!select.is_null(10)) frame.true_room = select.column_text(10);

    int description_nulls = 0;
    for (int c = 11; c < 15; ++c) description_nulls += select.is_null(c);
    if (description_nulls == 0) {
      if (!settings) throw db.error(fmt::format("{} has a description, but the map has no settings", what()));
      FrameDescription& description = stored.description.emplace();
      const std::span<const std::byte> embedding = select.column_blob(11), cosines = select.column_blob(12);
      if (!copy_floats(embedding, static_cast<std::size_t>(settings->embedding_dim), description.image_embedding)) {
        const std::string part = what() + ": image embedding";
        check_embedding_size(db, part, floats_of(db, embedding, part).size(), settings->embedding_dim);
      }
      if (!copy_floats(cosines, static_cast<std::size_t>(labels), description.cosines))
        check_cosine_count(db, what(), floats_of(db, cosines, what() + ": cosines").size(), labels);
      description.room = select.column_text(13);
      description.room_candidates = parse_room_candidates(db, select.column_text(14), what);
    } else if (description_nulls != 4) {
      throw db.error(fmt::format("{}: the description is incomplete", what()));
    }
  }
  check_positions(db, "frames");
  check_frame_index(db, frames);
  transaction.commit();
  // A writer checks the frames its writes name against those last read; a reader never writes.
  if (impl_->mode == Mode::ReadWrite) {
    std::vector<std::pair<std::string, std::string>> seen;
    seen.reserve(frames.size());
    for (const StoredFrame& f : frames) seen.emplace_back(f.frame.name, f.frame.sha256);
    impl_->remember(std::move(seen));
  }
  return frames;
}

void MapStore::put_descriptions(std::span<const std::pair<int, FrameDescription>> descriptions) {
  auto lock = impl_->lock();
  impl_->require_writable("store descriptions");
  Database& db = impl_->db;
  Transaction transaction(db, Transaction::Kind::Write);
  const MapSettings settings = require_settings(db, "store descriptions");
  const std::int64_t labels = label_count(db);
  if (!descriptions.empty()) forget_derived(db);
  Statement update(db,
                   "UPDATE frames SET image_embedding = ?1, cosines = ?2, room = ?3, room_candidates = ?4 "
                   "WHERE position = ?5 AND name = ?6 AND sha256 = ?7");
  for (const auto& [index, description] : descriptions) {
    const auto& [name, sha256] = impl_->seen_at(index, "a description");
    const std::string what = frame_what(name);
    check_embedding_size(db, what + ": image embedding", description.image_embedding.size(), settings.embedding_dim);
    check_cosine_count(db, what, description.cosines.size(), labels);
    update.bind_blob(1, float_bytes(description.image_embedding))
        .bind_blob(2, float_bytes(description.cosines))
        .bind_text(3, description.room)
        .bind_text(4, json_list(db, what + ": room candidates", description.room_candidates))
        .bind_int(5, index)
        .bind_text(6, name)
        .bind_text(7, sha256);
    update.run();
    impl_->require_one_change(index, "a description");
  }
  transaction.commit();
}

std::vector<std::optional<LocalFeatures>> MapStore::local_features(const std::string& extractor) const {
  auto lock = impl_->lock();
  const Database& db = impl_->db;
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  std::vector<std::optional<LocalFeatures>> features(frame_count(db));
  // A version-1 map opened read-only has no such table: none of its frames has local features.
  if (query_int(db, "SELECT count(*) FROM sqlite_master WHERE name = 'local_features'") == 1) {
    if (impl_->mode == Mode::ReadOnly) check_table(db, "local_features");  // a writer checked it on open
    Statement select(db,
                     "SELECT f.position, f.name, l.features FROM frames f JOIN local_features l ON l.name = f.name "
                     "WHERE l.extractor = ?1");
    select.bind_text(1, extractor);
    while (select.step()) {
      const std::string source = fmt::format("{}: {}: local features", db.file().string(), frame_what(select.column_text(1)));
      const std::span<const std::byte> blob = select.column_blob(2);
      features.at(select.column_int(0)) =
          parse_local_features({reinterpret_cast<const char*>(blob.data()), blob.size()}, source);
    }
  }
  transaction.commit();
  return features;
}

void MapStore::put_local_features(const std::string& extractor,
                                  std::span<const std::pair<int, LocalFeatures>> features) {
  auto lock = impl_->lock();
  impl_->require_writable("store local features");
  Database& db = impl_->db;
  Transaction transaction(db, Transaction::Kind::Write);
  Statement holds(db, "SELECT 1 FROM frames WHERE position = ?1 AND name = ?2 AND sha256 = ?3");
  Statement upsert(db, "INSERT OR REPLACE INTO local_features (name, extractor, features) VALUES (?1, ?2, ?3)");
  for (const auto& [index, frame_features] : features) {
    const auto& [name, sha256] = impl_->seen_at(index, "local features");
    holds.bind_int(1, index).bind_text(2, name).bind_text(3, sha256);
    if (!holds.step())
      throw db.error(fmt::format("cannot store local features for frame '{}': the map no longer holds it with the "
                                 "image it had (did another program change the map?)",
                                 name));
    holds.reset();
    const std::string bytes = serialize_local_features(frame_features);
    upsert.bind_text(1, name).bind_text(2, extractor).bind_blob(3, std::as_bytes(std::span(bytes)));
    upsert.run();
  }
  transaction.commit();
}

namespace {

constexpr const char* kNetVladKeys[] = {"netvlad_identity", "netvlad_checkpoint", "netvlad_config",
                                        "netvlad_config_values"};

// A patch blob: int32 patch sizes P, int32 patches per size, then float32 data.
std::string patch_blob(const NetVladDescriptors& d) {
  std::vector<std::int32_t> header = {static_cast<std::int32_t>(d.patches.size())};
  header.insert(header.end(), d.patches.begin(), d.patches.end());
  std::string bytes(header.size() * 4 + d.data.size() * 4, '\0');
  std::memcpy(bytes.data(), header.data(), header.size() * 4);
  if (!d.data.empty()) std::memcpy(bytes.data() + header.size() * 4, d.data.data(), d.data.size() * 4);
  return bytes;
}

NetVladDescriptors parse_patch_blob(const Database& db, std::span<const std::byte> blob, int dim,
                                    const std::string& what) {
  auto int_at = [&](std::size_t i) {
    std::int32_t v = 0;
    std::memcpy(&v, blob.data() + 4 * i, 4);
    return v;
  };
  const auto bad = [&](std::string_view why) { return db.error(fmt::format("{}: patch descriptors {}", what, why)); };
  if (blob.size() < 4 || int_at(0) < 0 || int_at(0) > 64 || blob.size() < 4 * (1 + static_cast<std::size_t>(int_at(0))))
    throw bad("have no valid header");
  NetVladDescriptors d;
  std::uint64_t floats = 0;
  for (int p = 0; p < int_at(0); ++p) {
    if (int_at(1 + p) < 0) throw bad("have a negative patch count");
    d.patches.push_back(int_at(1 + p));
    floats += static_cast<std::uint64_t>(d.patches.back()) * static_cast<std::uint64_t>(dim);
  }
  const std::size_t header = 4 * (1 + d.patches.size());
  if (blob.size() - header != floats * 4)
    throw bad(fmt::format("are {} bytes, their header says {}", blob.size(), header + floats * 4));
  d.data = floats_of(db, blob.subspan(header), what);
  return d;
}

}  // namespace

std::optional<NetVladModel> MapStore::netvlad_model() const {
  auto lock = impl_->lock();
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  std::map<std::string, std::string> values;
  Statement select(impl_->db, "SELECT key, value FROM settings WHERE key LIKE 'netvlad\\_%' ESCAPE '\\'");
  while (select.step()) values[select.column_text(0)] = select.column_text(1);
  transaction.commit();
  if (values.empty()) return std::nullopt;
  for (const char* key : kNetVladKeys)
    if (!values.contains(key)) throw impl_->db.error(fmt::format("setting '{}' is missing", key));
  return NetVladModel{values["netvlad_identity"], values["netvlad_checkpoint"], values["netvlad_config"],
                      values["netvlad_config_values"]};
}

std::vector<std::optional<std::vector<float>>> MapStore::netvlad_descriptors() const {
  const std::optional<NetVladModel> model = netvlad_model();
  auto lock = impl_->lock();
  const Database& db = impl_->db;
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  std::vector<std::optional<std::vector<float>>> out(frame_count(db));
  if (model && has_netvlad_tables(db)) {
    if (impl_->mode == Mode::ReadOnly) check_table(db, "netvlad");  // a writer checked it on open
    Statement select(db, "SELECT f.position, f.name, n.global FROM frames f JOIN netvlad n ON n.name = f.name "
                         "WHERE n.model = ?1");
    select.bind_text(1, model->descriptor_identity());
    while (select.step())
      out.at(select.column_int(0)) =
          floats_of(db, select.column_blob(2), frame_what(select.column_text(1)) + ": NetVLAD descriptor");
  }
  transaction.commit();
  return out;
}

std::optional<NetVladDescriptors> MapStore::patch_descriptors(int frame, int dim) const {
  auto lock = impl_->lock();
  const Database& db = impl_->db;
  if (!has_netvlad_tables(db)) return std::nullopt;
  Statement select(db, "SELECT f.name, p.patches FROM frames f JOIN netvlad_patches p ON p.name = f.name "
                       "WHERE f.position = ?1");
  select.bind_int(1, frame);
  if (!select.step()) return std::nullopt;
  return parse_patch_blob(db, select.column_blob(1), dim, frame_what(select.column_text(0)));
}

std::int64_t MapStore::patch_descriptor_bytes() const {
  auto lock = impl_->lock();
  if (!has_netvlad_tables(impl_->db)) return 0;
  return query_int(impl_->db, "SELECT coalesce(sum(length(patches)), 0) FROM netvlad_patches");
}

void MapStore::put_netvlad(const NetVladModel& model,
                           std::span<const std::pair<int, NetVladDescriptors>> descriptors) {
  auto lock = impl_->lock();
  impl_->require_writable("store NetVLAD descriptors");
  Database& db = impl_->db;
  Transaction transaction(db, Transaction::Kind::Write);
  raise_version(db, 3);
  forget_derived(db);
  const std::string identity = model.descriptor_identity();
  {
    Statement others(db, "SELECT name FROM netvlad WHERE model != ?1");
    others.bind_text(1, identity);
    std::vector<std::string> stale;
    while (others.step()) stale.push_back(others.column_text(0));
    Statement remove_global(db, "DELETE FROM netvlad WHERE name = ?1");
    Statement remove_patches(db, "DELETE FROM netvlad_patches WHERE name = ?1");
    for (const std::string& name : stale) {
      remove_global.bind_text(1, name).run();
      remove_patches.bind_text(1, name).run();
    }
  }
  Statement setting(db, "INSERT OR REPLACE INTO settings (key, value) VALUES (?1, ?2)");
  const std::string values[] = {model.identity, model.checkpoint, model.config_name, model.config_json};
  for (std::size_t k = 0; k < std::size(kNetVladKeys); ++k) setting.bind_text(1, kNetVladKeys[k]).bind_text(2, values[k]).run();
  Statement holds(db, "SELECT 1 FROM frames WHERE position = ?1 AND name = ?2 AND sha256 = ?3");
  Statement global(db, "INSERT OR REPLACE INTO netvlad (name, model, global) VALUES (?1, ?2, ?3)");
  Statement patches(db, "INSERT OR REPLACE INTO netvlad_patches (name, patches) VALUES (?1, ?2)");
  for (const auto& [index, d] : descriptors) {
    const auto& [name, sha256] = impl_->seen_at(index, "NetVLAD descriptors");
    holds.bind_int(1, index).bind_text(2, name).bind_text(3, sha256);
    if (!holds.step())
      throw db.error(fmt::format("cannot store NetVLAD descriptors for frame '{}': the map no longer holds it with "
                                 "the image it had (did another program change the map?)",
                                 name));
    holds.reset();
    global.bind_text(1, name).bind_text(2, identity).bind_blob(3, float_bytes(d.global)).run();
    const std::string bytes = patch_blob(d);
    patches.bind_text(1, name).bind_blob(2, std::as_bytes(std::span(bytes))).run();
  }
  transaction.commit();
}

std::vector<MapLabel> MapStore::room_labels() const {
  auto lock = impl_->lock();
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  std::vector<MapLabel> labels =
      read_labels(impl_->db, "SELECT text, embedding FROM room_labels ORDER BY text", "room label");
  transaction.commit();
  return labels;
}

void MapStore::put_room_labels(std::span<const MapLabel> labels) {
  auto lock = impl_->lock();
  impl_->require_writable("store room labels");
  Database& db = impl_->db;
  Transaction transaction(db, Transaction::Kind::Write);
  const MapSettings settings = require_settings(db, "store room labels");
  Statement insert(db, "INSERT INTO room_labels (text, embedding) VALUES (?1, ?2) ON CONFLICT (text) DO NOTHING");
  for (const MapLabel& label : labels) {
    check_embedding_size(db, fmt::format("room label '{}': embedding", label.text), label.embedding.size(),
                         settings.embedding_dim);
    insert.bind_text(1, label.text).bind_blob(2, float_bytes(label.embedding));
    insert.run();
  }
  transaction.commit();
}

std::optional<std::string> MapStore::cached_answer(const std::string& key) const {
  auto lock = impl_->lock();
  Statement select(impl_->db, "SELECT answer FROM answers WHERE key = ?1");
  select.bind_text(1, key);
  if (!select.step()) return std::nullopt;
  return select.column_text(0);
}

std::map<std::string, std::string> MapStore::cached_answers() const {
  auto lock = impl_->lock();
  std::map<std::string, std::string> answers;
  Statement select(impl_->db, "SELECT key, answer FROM answers");
  while (select.step()) answers.emplace(select.column_text(0), select.column_text(1));
  return answers;
}

void MapStore::put_cached_answer(const std::string& key, const std::string& answer) {
  auto lock = impl_->lock();
  impl_->require_writable("store an answer");
  Statement insert(impl_->db, "INSERT OR REPLACE INTO answers (key, answer) VALUES (?1, ?2)");
  insert.bind_text(1, key).bind_text(2, answer);
  insert.run();  // one statement outside a transaction is a transaction of its own
}

std::optional<std::vector<std::byte>> MapStore::derived(const std::string& key) const {
  auto lock = impl_->lock();
  const Database& db = impl_->db;
  if (!has_derived_table(db)) return std::nullopt;
  Transaction transaction(impl_->db, Transaction::Kind::Read);
  Statement select(db, "SELECT part, data FROM derived WHERE key = ?1 ORDER BY part");
  select.bind_text(1, key);
  std::optional<std::vector<std::byte>> data;
  for (std::int64_t part = 0; select.step(); ++part) {
    if (select.column_int(0) != part)
      throw db.error(fmt::format("derived data '{}' lacks its part {}", printable(key), part));
    const std::span<const std::byte> blob = select.column_blob(1);
    if (!data) data.emplace();
    data->insert(data->end(), blob.begin(), blob.end());
  }
  transaction.commit();
  return data;
}

bool MapStore::has_derived(const std::string& key) const {
  auto lock = impl_->lock();
  const Database& db = impl_->db;
  if (!has_derived_table(db)) return false;
  Statement select(db, "SELECT 1 FROM derived WHERE key = ?1 AND part = 0");
  select.bind_text(1, key);
  return select.step();
}

void MapStore::put_derived(const std::string& key, std::span<const std::byte> data) {
  auto lock = impl_->lock();
  impl_->require_writable("store derived data");
  Database& db = impl_->db;
  Transaction transaction(db, Transaction::Kind::Write);
  raise_version(db, 4);
  Statement remove(db, "DELETE FROM derived WHERE key = ?1");
  remove.bind_text(1, key).run();
  Statement insert(db, "INSERT INTO derived (key, part, data) VALUES (?1, ?2, ?3)");
  std::int64_t part = 0;
  do {
    const std::span<const std::byte> piece = data.subspan(0, std::min(data.size(), kDerivedPart));
    insert.bind_text(1, key).bind_int(2, part++).bind_blob(3, piece).run();
    data = data.subspan(piece.size());
  } while (!data.empty());
  transaction.commit();
}

}  // namespace fmloc
