// fmloc: vision-based robot localization with foundation models.
#include <fmt/format.h>

#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/option_names.hpp"
#include "cli/progress.hpp"
#include "fmloc/error.hpp"
#include "fmloc/log.hpp"
#include "fmloc/synthetic.hpp"
#include "fmloc/version.hpp"

namespace {

constexpr const char* kUsage = R"(usage: fmloc <command> [options]

commands:
  demo      map, localize, evaluate and learn landmarks on the synthetic office floor
  map       build a map from a reference sequence (build), inspect it (info, export), add labels
  localize  match a query sequence against a map, write RESULTS.csv
  eval      the paper's table: mean error and room detection per room, Recall@N
  align     move a query recording's poses into the reference recording's frame (image pairs)
  report    an HTML page of a results file: the table, a trajectory plot, query/match thumbnails
  landmarks learn which labels matter (leave-one-label-out or greedy), write a landmark list
  labels    suggest candidate object labels per room type from a language model
  models    download a CLIP model from the Hugging Face hub (models pull REPO_ID)
  embed     encode images and texts with a CLIP model, write a .safetensors file
  tokenize  print CLIP token ids of each text, one JSON array per line
  bench     benchmark the CLIP engine on a model with random weights (fmloc bench clip)

Run fmloc <command> --help for the options of a command; fmloc --version prints the version.
)";

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (std::string(argv[1]) == "--version") {
    std::printf("fmloc %s\n", fmloc::version());
    return 0;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  fmloc::register_synthetic_models();
  fmloc::set_log_callback([](fmloc::LogLevel, std::string_view message) {
    std::fprintf(stderr, "fmloc: warning: %.*s\n", static_cast<int>(message.size()), message.data());
  });
  fmloc::cli::stop_on_interrupt();
  // Past a file-size limit (ulimit -f, prlimit --fsize) a write then fails with EFBIG, which fmloc
  // reports and a rerun resumes from, instead of the signal killing it mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    if (command == "demo") return fmloc::cli::run_demo(args);
    if (command == "map") return fmloc::cli::run_map(args);
    if (command == "localize") return fmloc::cli::run_localize(args);
    if (command == "eval") return fmloc::cli::run_eval(args);
    if (command == "align") return fmloc::cli::run_align(args);
    if (command == "report") return fmloc::cli::run_report(args);
    if (command == "landmarks") return fmloc::cli::run_landmarks(args);
    if (command == "labels") return fmloc::cli::run_labels(args);
    if (command == "embed") return fmloc::cli::run_embed(args);
    if (command == "tokenize") return fmloc::cli::run_tokenize(args);
    if (command == "bench") return fmloc::cli::run_bench(args);
    if (command == "models") return fmloc::cli::run_models(args);
    std::fprintf(stderr, "fmloc: unknown command '%s' (see fmloc --help)\n", command.c_str());
    return 2;
  } catch (const fmloc::Cancelled& e) {
    std::fprintf(stderr, "\nfmloc %s: stopped: %s\n", command.c_str(), fmloc::cli::with_flag_names(e.what()).c_str());
    return 130;
  } catch (const fmloc::Error& e) {
    std::fprintf(stderr, "fmloc %s: error: %s\n", command.c_str(), fmloc::cli::with_flag_names(e.what()).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fmloc %s: internal error: %s\n", command.c_str(), e.what());
    return 3;
  }
}
