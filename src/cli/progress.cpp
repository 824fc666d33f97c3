#include "cli/progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>

namespace fmloc::cli {
namespace {

std::chrono::steady_clock::duration interval(bool terminal) {
  if (terminal) return std::chrono::milliseconds(100);
  double seconds = 10;
  if (const char* value = std::getenv("FMLOC_PROGRESS_INTERVAL")) {
    char* end = nullptr;
    const double parsed = std::strtod(value, &end);
    if (end != value && *end == '\0' && parsed >= 0) seconds = parsed;
  }
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
}

}  // namespace

ProgressLine::ProgressLine()
    : terminal_(::isatty(STDERR_FILENO) == 1), interval_(interval(terminal_)), last_(std::chrono::steady_clock::now()) {}

void ProgressLine::show(std::string_view text, bool final) {
  const auto now = std::chrono::steady_clock::now();
  if (!final && now - last_ < interval_) return;
  last_ = now;
  // On a terminal the line is cleared to its end, as a redraw may be shorter than the last.
  std::fprintf(stderr, "%s%.*s%s%s", terminal_ ? "\r" : "", static_cast<int>(text.size()), text.data(),
               terminal_ ? "\x1b[K" : "", final || !terminal_ ? "\n" : "");
  std::fflush(stderr);
}

void ProgressLine::images(std::string_view what, int done, int total, int rate_count, double seconds) {
  const double rate = seconds > 0 ? rate_count / seconds : 0;
  const std::string left = rate > 0 ? fmt::format(", {:.0f} s left", (total - done) / rate) : "";
  show(fmt::format("{}: {}/{} images ({:.0f}%), {:.1f} images/s{}", what, done, total,
                   total ? 100.0 * done / total : 100.0, rate, left),
       done >= total);
}

ProgressCallback progress_lines(const std::string& command) {
  auto lines = std::make_shared<std::map<Progress::Step, ProgressLine>>();
  return [command, lines](const Progress& p) {
    ProgressLine& line = (*lines)[p.step];
    switch (p.step) {
      case Progress::Step::Build:
      case Progress::Step::Describe: line.images(command, p.done, p.total, p.processed, p.seconds); break;
      case Progress::Step::LocalFeatures: line.images("local features", p.done, p.total, p.processed, p.seconds); break;
      case Progress::Step::Verify: line.images(command + " verify", p.done, p.total, p.processed, p.seconds); break;
      case Progress::Step::NetVlad: line.images(command + " NetVLAD", p.done, p.total, p.processed, p.seconds); break;
    }
    // The next call of the same step starts a new line.
    if (p.done >= p.total) lines->erase(p.step);
    return !interrupted();
  };
}

namespace {

std::atomic<bool> interrupt_requested = false;

extern "C" void on_interrupt(int) {
  interrupt_requested = true;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends fmloc at once
}

}  // namespace

void stop_on_interrupt() { std::signal(SIGINT, on_interrupt); }

bool interrupted() { return interrupt_requested; }

}  // namespace fmloc::cli
