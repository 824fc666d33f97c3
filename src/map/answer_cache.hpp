#pragma once
// Where answers of language-model and embedding servers are kept between runs. A map build stores
// them in the map (MapAnswerCache, map/room_proposers.hpp); localization never writes the map, so
// it looks answers up in the map's stored ones first and then in a cache of the caller's, where new
// answers go: in memory, or an SQLite file of its own (the fmloc command line's per-user cache).
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "llm/openai_client.hpp"
#include "map/sqlite.hpp"

namespace fmloc {

class MemoryAnswerCache : public AnswerCache {
 public:
  std::optional<std::string> get(const std::string& key) override;
  void put(const std::string& key, const std::string& value) override;

 private:
  std::mutex mutex_;
  std::map<std::string, std::string> answers_;
};

// An SQLite file with one table of answers, created (with its folder) when missing. An entry is
// at most kMaxServerAnswerBytes (key and answer): put skips a bigger one, get refuses one with an
// error naming the file.
class SqliteAnswerCache : public AnswerCache {
 public:
  // Throws fmloc::Error naming the file when it cannot be opened or created, or is not such a cache.
  explicit SqliteAnswerCache(const std::filesystem::path& file);
  std::optional<std::string> get(const std::string& key) override;
  void put(const std::string& key, const std::string& value) override;

 private:
  std::mutex mutex_;
  sqlite::Database db_;
};

// The answers a map stores (read only), then `next`, where new answers go.
class LayeredAnswerCache : public AnswerCache {
 public:
  LayeredAnswerCache(const std::map<std::string, std::string>& stored, AnswerCache& next)
      : stored_(stored), next_(next) {}
  std::optional<std::string> get(const std::string& key) override;
  void put(const std::string& key, const std::string& value) override { next_.put(key, value); }

 private:
  const std::map<std::string, std::string>& stored_;
  AnswerCache& next_;
};

// A SqliteAnswerCache opened at its first get or put (the first answer a server is needed for), so
// that runs that ask no server never touch the file. A file that cannot be created (its folder is
// read-only, HOME is missing) is a warning (log_warning), and the answers are kept in memory; an
// existing file that does not open throws fmloc::Error, as SqliteAnswerCache does.
class LazyAnswerCache : public AnswerCache {
 public:
  explicit LazyAnswerCache(std::filesystem::path file);
  std::optional<std::string> get(const std::string& key) override;
  void put(const std::string& key, const std::string& value) override;

 private:
  AnswerCache& cache();
  std::filesystem::path file_;
  std::mutex mutex_;
  std::unique_ptr<AnswerCache> cache_;
};

// A LazyAnswerCache of the file given, or an in-memory cache for an empty path.
std::unique_ptr<AnswerCache> open_answer_cache(const std::filesystem::path& file);

}  // namespace fmloc
