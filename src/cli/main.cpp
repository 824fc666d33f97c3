// fmloc: vision-based robot localization with foundation models.
#include <fmt/format.h>

#include <csignal>
#include <cstdio>
#include <algorithm>
#include <exception>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/command_options.hpp"
#include "cli/progress.hpp"
#include "fmloc/core.hpp"
#include "fmloc/version.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(fmloc::cli::usage().c_str(), argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (std::string(argv[1]) == "--version") {
    std::printf("fmloc %s\n", fmloc::version());
    return 0;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (std::ranges::find(fmloc::cli::commands(), command, &fmloc::cli::Command::name) == fmloc::cli::commands().end()) {
    std::fprintf(stderr, "fmloc: unknown command '%s' (see fmloc --help)\n", command.c_str());
    return 2;
  }
  fmloc::set_log_callback([](fmloc::LogLevel, std::string_view message) {
    std::fprintf(stderr, "fmloc: warning: %s\n", fmloc::printable(fmloc::cli::with_flag_names(std::string(message))).c_str());
  });
  fmloc::cli::stop_on_interrupt();
  // Past a file-size limit (ulimit -f, prlimit --fsize) a write then fails with EFBIG, which fmloc
  // reports and a rerun resumes from, instead of the signal killing it mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    return fmloc::cli::run_command(fmloc::cli::commands(), args);
  } catch (const fmloc::Cancelled& e) {
    std::fprintf(stderr, "\nfmloc %s: stopped: %s\n", command.c_str(), fmloc::printable(fmloc::cli::with_flag_names(e.what())).c_str());
    return 130;
  } catch (const fmloc::Error& e) {
    std::fprintf(stderr, "fmloc %s: error: %s\n", command.c_str(), fmloc::printable(fmloc::cli::with_flag_names(e.what())).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fmloc %s: internal error: %s\n", command.c_str(), fmloc::printable(e.what()).c_str());
    return 3;
  }
}
