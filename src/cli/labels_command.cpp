// fmloc labels suggest: candidate object labels from a language model (the paper's future work).
#include <fmt/format.h>


#include "cli/command_options.hpp"
#include "cli/commands.hpp"
#include "fmloc/files.hpp"
#include "fmloc/landmarks.hpp"

namespace fmloc::cli {
namespace {

std::string help() {
  const LabelSuggestOptions d;
  return fmt::format(R"(usage: fmloc labels suggest --llm-url URL --llm-model NAME --out FILE [options]

Asks a language model, for each room type, for the static, distinctive objects found there,
normalizes its answers, drops what COCO and the indoor list already have, and writes the new
labels to FILE (every prompt in its header comments) for map build --extra-labels or map
add-labels. The model's answers are not grounded in any place: study the candidates with
fmloc landmarks learn before trusting them.

options:
  --llm-url URL      an OpenAI-compatible server (llama-server, Ollama, vLLM, OpenAI); the API key
                     comes from FMLOC_LLM_API_KEY (else OPENAI_API_KEY) and goes only there
  --llm-model NAME   the server's model
  --llm-api NAME     completions or chat (default {})
  --llm-samples N    answers per room (default {})
  --llm-temperature T  sampling temperature (default {})
  --rooms FILE       the room types to ask about, one per line (default data/room_labels.txt)
  --per-room N       objects asked for and kept per room (default {})
  --prompt TEXT      the question, {{room}} the room type, {{n}} --per-room (default "{}")
  --answer-cache FILE  where answers are kept, so that a second run asks nothing (default
                     $XDG_CACHE_HOME/fmloc/answers.sqlite, else ~/.cache/fmloc/answers.sqlite)
  --server-deadline S  seconds a request may take, answer included (default {})
  --config FILE      a TOML file of these options, keys named like the long flags
  --out FILE         the label file to write
)",
                     d.llm.api, d.llm.samples, d.llm.temperature, d.per_room, d.prompt, d.server_deadline_s);
}

int run_suggest(const std::vector<std::string>& argv) {
  const Args args("fmloc labels suggest", argv,
                  {{"llm-url", true}, {"llm-model", true}, {"llm-api", true}, {"llm-samples", true},
                   {"llm-temperature", true}, {"rooms", true}, {"per-room", true}, {"prompt", true},
                   {"answer-cache", true}, {"server-deadline", true}, {"config", true}, {"out", true},
                   {"help", false}});
  if (print_help_if_asked(args, help())) return 0;
  const std::string out_file = args.required("out");
  LabelSuggestOptions o;
  o.llm.url = args.required("llm-url");
  o.llm.model = args.required("llm-model");
  o.llm.api = args.last("llm-api").value_or(o.llm.api);
  o.llm.samples = args.positive_int("llm-samples", o.llm.samples);
  o.llm.temperature = args.number("llm-temperature", o.llm.temperature);
  if (const auto file = args.last("rooms")) o.rooms = read_label_file(*file);
  o.per_room = args.positive_int("per-room", o.per_room);
  o.prompt = args.last("prompt").value_or(o.prompt);
  o.answer_cache = args.last("answer-cache").value_or(user_answer_cache().string());
  o.server_deadline_s = args.number("server-deadline", o.server_deadline_s);

  const LabelSuggestions suggestions = suggest_labels(o);
  write_file_atomic(out_file, label_suggestions_text(suggestions));
  for (const SuggestedRoom& room : suggestions.rooms)
    fmt::print("{}: {} new ({} known already)\n", room.room, room.labels.size(), room.known.size());
  fmt::print("{} candidate labels from {} written to {}; next: fmloc map add-labels MAP {}, then fmloc landmarks "
             "learn\n",
             suggestions.labels.size(), suggestions.server, out_file, out_file);
  return 0;
}

}  // namespace

int run_labels(const std::vector<std::string>& args) { return run_subcommand(args, "labels", "suggest", help(), run_suggest); }

}  // namespace fmloc::cli
