// fmloc models pull: downloads a CLIP model from a Hugging Face model repository and prints the
// folder that --model takes.
#include <fmt/format.h>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "fmloc/core.hpp"
#include "fmloc/hub.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  return flags.rows<PullOptions>();
}


// 532 B, 1.1 kB, 6.9 MB, 1.7 GB.
std::string human_size(double bytes) {
  if (bytes < 1e3) return fmt::format("{:.0f} B", bytes);
  if (bytes < 1e6) return fmt::format("{:.1f} kB", bytes / 1e3);
  if (bytes < 1e9) return fmt::format("{:.1f} MB", bytes / 1e6);
  return fmt::format("{:.2f} GB", bytes / 1e9);
}

// One progress line per file (cli/progress.hpp).
class ProgressBar {
 public:
  bool operator()(const DownloadProgress& p) {
    if (p.file != file_) {
      file_ = p.file;
      line_ = ProgressLine();
    }
    const double rate = p.seconds > 0 ? (p.bytes_done - p.resumed_from) / p.seconds : 0;
    std::string line = fmt::format("{:<28}", p.file);
    if (p.bytes_total > 0) {
      const int filled = static_cast<int>(20.0 * p.bytes_done / p.bytes_total);
      line += fmt::format(" [{:#<{}}{:-<{}}] {} / {}", "", filled, "", 20 - filled, human_size(p.bytes_done),
                          human_size(p.bytes_total));
    } else {
      line += fmt::format(" {}", human_size(p.bytes_done));
    }
    line += fmt::format("  {}/s", human_size(rate));
    if (p.finished && p.resumed_from > 0) line += fmt::format(" (resumed at {})", human_size(p.resumed_from));
    line_.show(line, p.finished);
    return !interrupted();
  }

 private:
  std::string file_;
  ProgressLine line_;
};

}  // namespace

std::string models_pull_help() {
  return R"(usage: fmloc models pull REPO_ID [--revision REV] [--dir DIR]

Downloads a CLIP model from a Hugging Face model repository (e.g. openai/clip-vit-base-patch32)
and prints the model folder on stdout, for --model. Fetches config.json, model.safetensors,
preprocessor_config.json, vocab.json, merges.txt, tokenizer_config.json, special_tokens_map.json,
open_clip_config.json and open_clip_model.safetensors, skipping those the repository lacks.
Files go to the Hugging Face cache (shared with huggingface_hub and transformers) unless --dir is
given. An interrupted download resumes on the next run (only from the same ETag and commit), and
one that receives no byte for 60 s stops so that the next run resumes it. Every file is checked
against the size and checksum the hub announces (the sha256 of a large file, the git blob SHA-1
of a small one) before it is put in place; complete files are not fetched again.

options:
)" + flags().help() + R"(
environment:
  HF_ENDPOINT      the hub (default https://huggingface.co)
  HF_TOKEN         access token for private and gated repositories (sent only to the hub)
  HF_HUB_CACHE     the cache (default $HF_HOME/hub, else ~/.cache/huggingface/hub)
)";
}

int run_models_pull(const std::vector<std::string>& argv) {
  const Args args("fmloc models pull", argv, flags().specs());
  if (print_help_if_asked(args, models_pull_help())) return 0;
  if (args.positionals().size() != 1)
    throw Error(args.positionals().empty() ? "give the repository id, e.g. openai/clip-vit-base-patch32"
                                           : "unexpected argument '" + args.positionals()[1] + "' (one REPO_ID)");
  PullOptions options;
  apply(args, options);
  if (args.last("dir") && options.local_dir.empty()) throw Error("--dir needs a folder");
  ProgressBar bar;
  options.progress = [&bar](const DownloadProgress& p) { return bar(p); };
  const PullResult result = pull_model(args.positionals()[0], options);
  for (const PulledFile& f : result.files) {
    if (f.state == PulledFileState::AlreadyComplete)
      std::fprintf(stderr, "%-28s already complete (%s)\n", printable(f.name).c_str(), human_size(f.size).c_str());
    else if (f.state == PulledFileState::NotInRepository)
      std::fprintf(stderr, "%-28s not in the repository, skipped\n", printable(f.name).c_str());
  }
  std::printf("%s\n", result.model_dir.c_str());
  return std::fflush(stdout) == 0 ? 0 : 1;
}

}  // namespace fmloc::cli
