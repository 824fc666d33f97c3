// fmloc labels suggest: candidate object labels from a language model (the paper's future work).
#include <fmt/format.h>


#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/core.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::cli {
namespace {

Flags flags() {
  Flags flags;
  return flags.rows<LabelSuggestOptions>()
      .help_of("llm-url",
               "an OpenAI-compatible server (llama-server, Ollama, vLLM, OpenAI); the API key\n"
               "comes from FMLOC_LLM_API_KEY (else OPENAI_API_KEY) and goes only there")
      .help_of("llm-samples", "answers per room")
      .own("config", "FILE", "a TOML file of these options, keys named like the long flags")
      .own("out", "FILE", "the label file to write");
}

}  // namespace

std::string labels_suggest_help() {
  return R"(usage: fmloc labels suggest --llm-url URL --llm-model NAME --out FILE [options]

Asks a language model, for each room type, for the static, distinctive objects found there,
normalizes its answers, drops what COCO and the indoor list already have, and writes the new
labels to FILE (every prompt in its header comments) for map build --extra-labels or map
add-labels. The model's answers are not grounded in any place: study the candidates with
fmloc landmarks learn before trusting them.

options:
)" + flags().help();
}

int run_labels_suggest(const std::vector<std::string>& argv) {
  const Args args("fmloc labels suggest", argv, flags().specs());
  if (print_help_if_asked(args, labels_suggest_help())) return 0;
  const std::string out_file = args.required("out");
  LabelSuggestOptions o;
  o.llm.url = args.required("llm-url");
  o.llm.model = args.required("llm-model");
  apply(args, o, {"llm.api", "llm.samples", "llm.temperature", "per_room", "prompt", "answer_cache", "server_deadline_s"});
  if (const auto file = args.last("rooms")) o.rooms = read_label_file(*file);
  if (!args.last("answer-cache")) o.answer_cache = user_answer_cache();

  const LabelSuggestions suggestions = suggest_labels(o);
  write_file_atomic(out_file, label_suggestions_text(suggestions));
  for (const SuggestedRoom& room : suggestions.rooms)
    fmt::print("{}: {} new ({} known already)\n", printable(room.room), room.labels.size(), room.known.size());
  fmt::print("{} candidate labels from {} written to {}; next: fmloc map add-labels MAP {}, then fmloc landmarks "
             "learn\n",
             suggestions.labels.size(), suggestions.server, out_file, out_file);
  return 0;
}


}  // namespace fmloc::cli
