// fmloc tokenize: CLIP token ids of each text, with start and end tokens, no padding, no truncation.
#include <cstdio>

#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/hub.hpp"

namespace fmloc::cli {

namespace {

constexpr const char* kHelp = R"(usage: fmloc tokenize --model DIR [--] TEXT...

Prints one JSON array of token ids per TEXT, with the start and end tokens, without padding or
truncation. Every argument after -- is a TEXT, even one that starts with '-'.

options:
  --model DIR   model folder: its vocab.json + merges.txt, else CLIP's BPE file shipped with fmloc
)";

}  // namespace

std::string tokenize_help() { return kHelp; }

int run_tokenize(const std::vector<std::string>& argv) {
  const Args args("fmloc tokenize", argv, {{"model", true}, {"help", false}});
  if (print_help_if_asked(args, kHelp)) return 0;
  const ClipTokenizer tokenizer = ClipTokenizer::load(resolve_model_dir(args.required("model")));
  std::string out;
  for (const auto& text : args.positionals()) {
    out += '[';
    bool first = true;
    for (auto id : tokenizer.tokenize(text)) {
      if (!first) out += ", ";
      out += std::to_string(id);
      first = false;
    }
    out += "]\n";
  }
  std::fwrite(out.data(), 1, out.size(), stdout);
  return std::fflush(stdout) == 0 ? 0 : 1;
}

}  // namespace fmloc::cli
