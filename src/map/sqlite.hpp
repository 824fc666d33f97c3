#pragma once
// A thin RAII layer over the sqlite3 C API. Every failure throws fmloc::Error with a one-line
// message "<database file>: <SQLite's message>".
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

#include "fmloc/core.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace fmloc::sqlite {

class Database {
 public:
  // flags: SQLITE_OPEN_* as for sqlite3_open_v2 (never SQLITE_OPEN_URI: the path is taken as is).
  // Sets a busy timeout, so that a lock held by another process is waited for instead of failing,
  // and distrusts the file: defensive mode, no triggers, no views, no functions of the schema.
  Database(const std::filesystem::path& file, int flags);
  ~Database();
  Database(Database&& other) noexcept;
  Database& operator=(Database&&) = delete;

  const std::filesystem::path& file() const { return file_; }
  sqlite3* handle() const { return db_; }

  // Runs SQL that returns no rows; it may hold several statements.
  void exec(const char* sql);
  // Rows the last INSERT, UPDATE or DELETE changed.
  int changes() const;

  // "<file>: <problem>", for problems found by the caller (a corrupt value, a bad argument).
  Error error(std::string_view problem) const;
  // Throws the error of the last failed call on this connection.
  [[noreturn]] void throw_last_error() const;

 private:
  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
};

// A prepared statement. Parameters are numbered from 1 and result columns from 0, as in SQLite.
class Statement {
 public:
  Statement(const Database& db, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind_null(int index);
  Statement& bind_int(int index, std::int64_t value);
  Statement& bind_double(int index, double value);
  Statement& bind_text(int index, std::string_view value);
  Statement& bind_blob(int index, std::span<const std::byte> value);  // empty = an empty blob, not NULL

  // Advances to the next row: true when there is one, false when the statement is done.
  bool step();
  // Steps until done, then resets, for a statement that returns no rows and is run again.
  void run();
  // Ends the current run and clears the bindings.
  void reset();

  int column_type(int column) const;  // SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB, SQLITE_NULL
  bool is_null(int column) const;
  std::int64_t column_int(int column) const;
  double column_double(int column) const;
  std::string column_text(int column) const;
  // Valid until the next step or reset.
  std::span<const std::byte> column_blob(int column) const;

 private:
  const Database* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// BEGIN on construction, ROLLBACK on destruction unless commit() succeeded.
class Transaction {
 public:
  enum class Kind {
    Read,   // BEGIN: a consistent snapshot for several statements
    Write,  // BEGIN IMMEDIATE: takes the write lock at once, so two writers never deadlock upgrading
  };
  Transaction(Database& db, Kind kind);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit();

 private:
  Database& db_;
  bool committed_ = false;
};

}  // namespace fmloc::sqlite
