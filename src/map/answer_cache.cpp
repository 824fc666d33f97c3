#include "map/answer_cache.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <system_error>

#include "io/log.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {

// PRAGMA application_id of an answer cache, "FMLA" (a map is "FMLO").
constexpr int kAnswerCacheApplicationId = 0x464D4C41;

}  // namespace

std::optional<std::string> MemoryAnswerCache::get(const std::string& key) {
  const std::lock_guard lock(mutex_);
  const auto it = answers_.find(key);
  if (it == answers_.end()) return std::nullopt;
  return it->second;
}

void MemoryAnswerCache::put(const std::string& key, const std::string& value) {
  const std::lock_guard lock(mutex_);
  answers_[key] = value;
}

namespace {

sqlite::Database open_cache_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  sqlite::Database db(file, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  sqlite::Statement id(db, "PRAGMA application_id");
  id.step();
  const std::int64_t application_id = id.column_int(0);
  sqlite::Statement tables(db, "SELECT count(*) FROM sqlite_master");
  tables.step();
  if (tables.column_int(0) == 0) {
    db.exec(("PRAGMA application_id = " + std::to_string(kAnswerCacheApplicationId) +
             "; CREATE TABLE IF NOT EXISTS answers (key TEXT PRIMARY KEY, answer TEXT NOT NULL)")
                .c_str());
  } else if (application_id != kAnswerCacheApplicationId) {
    throw db.error("not an fmloc answer cache (LocalizerOptions::answer_cache names another file)");
  }
  return db;
}

}  // namespace

SqliteAnswerCache::SqliteAnswerCache(const std::filesystem::path& file) : db_(open_cache_file(file)) {}

std::optional<std::string> SqliteAnswerCache::get(const std::string& key) {
  const std::lock_guard lock(mutex_);
  sqlite::Statement select(db_, "SELECT answer FROM answers WHERE key = ?1");
  select.bind_text(1, key);
  if (!select.step()) return std::nullopt;
  // A cache file from anyone: an entry past the servers' cap is not copied and parsed.
  if (const std::size_t bytes = select.column_blob(0).size(); bytes > kMaxServerAnswerBytes)
    throw db_.error(fmt::format("a cached answer of {} bytes, more than the {} MiB of a server's answer; remove the "
                                "file (it is only a cache)",
                                bytes, kMaxServerAnswerBytes >> 20));
  return select.column_text(0);
}

void SqliteAnswerCache::put(const std::string& key, const std::string& value) {
  // Never kept: what no server answer can be would only grow the file (the run uses it all the same).
  if (key.size() + value.size() > kMaxServerAnswerBytes) return;
  const std::lock_guard lock(mutex_);
  sqlite::Statement insert(db_, "INSERT OR REPLACE INTO answers (key, answer) VALUES (?1, ?2)");
  insert.bind_text(1, key).bind_text(2, value);
  insert.run();
}

std::optional<std::string> LayeredAnswerCache::get(const std::string& key) {
  const auto it = stored_.find(key);
  if (it != stored_.end()) return it->second;
  return next_.get(key);
}

LazyAnswerCache::LazyAnswerCache(std::filesystem::path file) : file_(std::move(file)) {}

AnswerCache& LazyAnswerCache::cache() {
  const std::lock_guard lock(mutex_);
  if (cache_) return *cache_;
  std::error_code ec;
  const bool existed = std::filesystem::exists(file_, ec);
  try {
    cache_ = std::make_unique<SqliteAnswerCache>(file_);
  } catch (const Error& e) {
    if (existed) throw;  // a file of someone's that is no cache, or unreadable: not ours to replace
    log_warning(fmt::format("the answer cache cannot be created ({}); this run keeps the servers' answers in memory, "
                            "they will not be kept for the next run",
                            printable(e.what())));
    cache_ = std::make_unique<MemoryAnswerCache>();
  }
  return *cache_;
}

std::optional<std::string> LazyAnswerCache::get(const std::string& key) { return cache().get(key); }

void LazyAnswerCache::put(const std::string& key, const std::string& value) { cache().put(key, value); }

std::unique_ptr<AnswerCache> open_answer_cache(const std::filesystem::path& file) {
  if (file.empty()) return std::make_unique<MemoryAnswerCache>();
  return std::make_unique<LazyAnswerCache>(file);
}

}  // namespace fmloc
