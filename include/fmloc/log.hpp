#pragma once
// Where fmloc's warnings go. The library itself never prints: without a callback they are dropped.
//
//   fmloc::set_log_callback([](fmloc::LogLevel, std::string_view message) {
//     std::fprintf(stderr, "fmloc: warning: %.*s\n", int(message.size()), message.data());
//   });
#include <functional>
#include <string_view>

#include "fmloc/export.hpp"

namespace fmloc {

enum class LogLevel {
  Warning,  // the work goes on, but not quite as asked (a language model named no room, ...)
};

using LogCallback = std::function<void(LogLevel level, std::string_view message)>;

// Replaces the callback for every fmloc call of the process (an empty one drops the messages). It
// may be called from any thread fmloc works on, one message at a time.
FMLOC_API void set_log_callback(LogCallback callback);

}  // namespace fmloc
