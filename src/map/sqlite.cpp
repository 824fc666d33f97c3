#include "map/sqlite.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <cstring>
#include <utility>

#include "io/text.hpp"

namespace fmloc::sqlite {

namespace {

// How long a call waits for a lock another connection holds (a writer's commit) before failing.
constexpr int kBusyTimeoutMs = 10000;

// SQLite reads a null pointer as NULL; an empty text or blob needs a valid one.
const char* non_null(const void* data) { return data ? static_cast<const char*>(data) : ""; }

}  // namespace

Database::Database(const std::filesystem::path& file, int flags) : file_(file) {
  const int rc = sqlite3_open_v2(file.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw error(message);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, kBusyTimeoutMs);
  // A database file may come from anyone (a shared map): no SQL of its own runs (triggers, views,
  // functions in its schema), and no statement can corrupt it on purpose (defensive mode).
  const std::pair<int, int> hardening[] = {{SQLITE_DBCONFIG_DEFENSIVE, 1},
                                           {SQLITE_DBCONFIG_ENABLE_TRIGGER, 0},
                                           {SQLITE_DBCONFIG_ENABLE_VIEW, 0},
                                           {SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0}};
  for (const auto& [option, value] : hardening)
    if (sqlite3_db_config(db_, option, value, nullptr) != SQLITE_OK) throw_last_error();
}

int Database::changes() const { return sqlite3_changes(db_); }

Database::~Database() { sqlite3_close_v2(db_); }

Database::Database(Database&& other) noexcept : file_(std::move(other.file_)), db_(std::exchange(other.db_, nullptr)) {}

void Database::exec(const char* sql) {
  if (sqlite3_exec(db_, sql, nullptr, nullptr, nullptr) != SQLITE_OK) throw_last_error();
}

Error Database::error(std::string_view problem) const { return Error(fmt::format("{}: {}", file_.string(), problem)); }

void Database::throw_last_error() const {
  // A read-only connection cannot roll back the journal an interrupted writer left; SQLite's own
  // message for that ("attempt to write a readonly database") would mislead.
  if (sqlite3_extended_errcode(db_) == SQLITE_READONLY_ROLLBACK) {
    throw error(fmt::format("an interrupted write left a journal to roll back; roll it back with: sqlite3 {} "
                            "'PRAGMA quick_check' (or any fmloc command that writes the map)",
                            shell_word(file_.string())));
  }
  // A full disk, a file-size limit: SQLite says "disk I/O error"; the system may say which.
  const int code = sqlite3_errcode(db_) & 0xff;  // the primary code of an extended one
  if (code == SQLITE_IOERR || code == SQLITE_FULL) {
    const int system = sqlite3_system_errno(db_);
    throw error(fmt::format("{} ({})", sqlite3_errmsg(db_),
                            system != 0 ? std::strerror(system) : "is the disk full, or the file past a size limit?"));
  }
  throw error(sqlite3_errmsg(db_));
}

Statement::Statement(const Database& db, std::string_view sql) : db_(&db) {
  if (sqlite3_prepare_v2(db.handle(), sql.data(), static_cast<int>(sql.size()), &stmt_, nullptr) != SQLITE_OK) {
    db.throw_last_error();
  }
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::bind_null(int index) {
  if (sqlite3_bind_null(stmt_, index) != SQLITE_OK) db_->throw_last_error();
  return *this;
}

Statement& Statement::bind_int(int index, std::int64_t value) {
  if (sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK) db_->throw_last_error();
  return *this;
}

Statement& Statement::bind_double(int index, double value) {
  if (sqlite3_bind_double(stmt_, index, value) != SQLITE_OK) db_->throw_last_error();
  return *this;
}

Statement& Statement::bind_text(int index, std::string_view value) {
  if (sqlite3_bind_text64(stmt_, index, non_null(value.data()), value.size(), SQLITE_TRANSIENT, SQLITE_UTF8) !=
      SQLITE_OK) {
    db_->throw_last_error();
  }
  return *this;
}

Statement& Statement::bind_blob(int index, std::span<const std::byte> value) {
  if (sqlite3_bind_blob64(stmt_, index, non_null(value.data()), value.size(), SQLITE_TRANSIENT) != SQLITE_OK) {
    db_->throw_last_error();
  }
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_->throw_last_error();
}

void Statement::run() {
  while (step()) {
  }
  reset();
}

void Statement::reset() {
  // sqlite3_reset repeats the error of a failed step, which step has already thrown.
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

int Statement::column_type(int column) const { return sqlite3_column_type(stmt_, column); }

bool Statement::is_null(int column) const { return column_type(column) == SQLITE_NULL; }

std::int64_t Statement::column_int(int column) const { return sqlite3_column_int64(stmt_, column); }

double Statement::column_double(int column) const { return sqlite3_column_double(stmt_, column); }

std::string Statement::column_text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_, column);
  if (!text) return {};
  return std::string(reinterpret_cast<const char*>(text),
                     static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column)));
}

std::span<const std::byte> Statement::column_blob(int column) const {
  const void* blob = sqlite3_column_blob(stmt_, column);
  if (!blob) return {};
  return {static_cast<const std::byte*>(blob), static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column))};
}

Transaction::Transaction(Database& db, Kind kind) : db_(db) {
  db_.exec(kind == Kind::Write ? "BEGIN IMMEDIATE" : "BEGIN");
}

Transaction::~Transaction() {
  // SQLite may already have rolled back by itself after some errors (a full disk, say).
  if (!committed_ && !sqlite3_get_autocommit(db_.handle())) {
    sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
  }
}

void Transaction::commit() {
  db_.exec("COMMIT");
  committed_ = true;
}

}  // namespace fmloc::sqlite
