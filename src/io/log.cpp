#include "io/log.hpp"

#include <mutex>

namespace fmloc {
namespace {

struct Logger {
  std::mutex mutex;  // one message at a time, and no callback replaced while one runs
  LogCallback callback;
};

Logger& logger() {
  static Logger l;
  return l;
}

}  // namespace

void set_log_callback(LogCallback callback) {
  Logger& l = logger();
  const std::lock_guard lock(l.mutex);
  l.callback = std::move(callback);
}

void log_warning(std::string_view message) {
  Logger& l = logger();
  const std::lock_guard lock(l.mutex);
  if (l.callback) l.callback(LogLevel::Warning, message);
}

}  // namespace fmloc
