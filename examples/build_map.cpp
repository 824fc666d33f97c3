// Builds an fmloc map from a reference sequence (images with camera poses) with a progress bar;
// Ctrl-C stops the build cleanly, and running the program again resumes it.
//
//   build_map MODEL SEQUENCE MAP
#include <fmloc/fmloc.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <string>

namespace {

std::atomic<bool> stop_requested = false;

extern "C" void on_interrupt(int) { stop_requested = true; }

bool draw(const fmloc::Progress& p) {
  const int width = 30, filled = p.total ? width * p.done / p.total : width;
  std::fprintf(stderr, "\r[%s%s] %d/%d images", std::string(filled, '#').c_str(), std::string(width - filled, '-').c_str(),
               p.done, p.total);
  if (p.done == p.total) std::fprintf(stderr, "\n");
  return !stop_requested;  // false: fmloc stops after the batch it is on
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s MODEL SEQUENCE MAP\n", argv[0]);
    return 2;
  }
  std::signal(SIGINT, on_interrupt);
  try {
    const fmloc::MapBuildSummary done = fmloc::build_map(argv[2], argv[3], {.model = argv[1], .on_progress = draw});
    std::printf("%s: %d frames, %d described now, %d already described\n", argv[3], done.frames, done.encoded,
                done.already_described);
  } catch (const fmloc::Cancelled&) {
    std::fprintf(stderr, "\nstopped; run the same command again to resume\n");
    return 130;
  } catch (const fmloc::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
