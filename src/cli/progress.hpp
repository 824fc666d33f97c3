#pragma once
// Progress of long work on stderr. On a terminal it is one line, redrawn in place at most ten times
// a second. Where stderr is not a terminal (a log, a pipe, CI) it is at most one line every 10 s
// (FMLOC_PROGRESS_INTERVAL=SECONDS sets another interval), plus the final line.
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "fmloc/fmloc.hpp"

namespace fmloc::cli {

class ProgressLine {
 public:
  ProgressLine();
  // Shows text; final ends the line and is always shown.
  void show(std::string_view text, bool final);
  // "<what>: 64/200 images (32%), 10.5 images/s, 13 s left": `rate_count` of them in `seconds`.
  void images(std::string_view what, int done, int total, int rate_count, double seconds);

 private:
  bool terminal_;
  std::chrono::steady_clock::duration interval_;
  std::chrono::steady_clock::time_point last_;
};

// The progress lines of an API call made by `command` ("localize": "localize: 3/10 images",
// "localize verify: ...", "local features: ..."; "map build: ..."). It returns false once the
// user pressed Ctrl-C (interrupted()), which stops the call.
ProgressCallback progress_lines(const std::string& command);

// Ctrl-C asks the running work to stop at its next progress report; a second Ctrl-C kills fmloc.
void stop_on_interrupt();
bool interrupted();

}  // namespace fmloc::cli
