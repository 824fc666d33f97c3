// landmarks.hpp: candidate object labels from a language model (the paper's future work).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "descriptor/label_list.hpp"
#include "fmloc/landmarks.hpp"
#include "io/parallel.hpp"
#include "io/text.hpp"
#include "llm/llm_room_proposer.hpp"
#include "llm/object_answers.hpp"
#include "llm/openai_client.hpp"
#include "map/answer_cache.hpp"

namespace fmloc {
namespace {

// Tokens an answer may take: a few per object, and an introduction.
int max_tokens(int per_room) { return 16 * per_room + 32; }

// text with every occurrence of placeholder (never empty) replaced by value; the search goes on
// after each inserted value, so a value that contains the placeholder is not expanded again.
std::string replace_every(std::string text, std::string_view placeholder, std::string_view value) {
  for (std::size_t at = text.find(placeholder); at != std::string::npos; at = text.find(placeholder, at + value.size())) {
    text.replace(at, placeholder.size(), value);
  }
  return text;
}

void check_options(const LabelSuggestOptions& o) {
  o.check();
  try {
    parse_llm_api(o.llm.api);
  } catch (const Error& e) {
    throw Error(std::string("LabelSuggestOptions::llm.api: ") + e.what());
  }
}

}  // namespace

LabelSuggestions suggest_labels(const LabelSuggestOptions& options) {
  check_options(options);
  const std::vector<std::string> rooms = options.rooms.empty() ? default_room_labels() : options.rooms;
  extend_labels({}, rooms, "LabelSuggestOptions::rooms");  // no duplicates, no empty ones
  const std::vector<std::string> known = options.known_labels.empty() ? default_object_labels() : options.known_labels;
  const LlmApi api = parse_llm_api(options.llm.api);

  HttpOptions http;
  http.deadline_s = options.server_deadline_s;
  const std::unique_ptr<AnswerCache> cache = open_answer_cache(options.answer_cache);
  OpenAiClient client(options.llm.url, http, cache.get());
  const SamplingOptions sampling{.n = options.llm.samples,
                                 .temperature = options.llm.temperature,
                                 .max_tokens = max_tokens(options.per_room),
                                 .stop = {},
                                 .seed = 0};

  LabelSuggestions suggestions;
  suggestions.server = fmt::format("{} model {} api {} samples {} temperature {}", client.base_url(), options.llm.model,
                                   llm_api_name(api), options.llm.samples, options.llm.temperature);
  suggestions.rooms.resize(rooms.size());
  std::vector<std::vector<std::string>> named(rooms.size());
  parallel_for(static_cast<int>(rooms.size()), [&](int r) {
    SuggestedRoom& room = suggestions.rooms[r];
    room.room = rooms[r];
    room.prompt = replace_every(replace_every(options.prompt, "{room}", rooms[r]), "{n}", std::to_string(options.per_room));
    const std::vector<std::string> answers = api == LlmApi::Chat
                                                 ? client.chat(options.llm.model, room.prompt, sampling)
                                                 : client.completions(options.llm.model, room.prompt, sampling);
    named[r] = ranked_objects(answers);
  }, http.max_in_flight);

  // In room order, so that the result does not depend on which answer came first.
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    SuggestedRoom& room = suggestions.rooms[r];
    for (std::string& object : named[r]) {
      const auto same = [&](const std::string& label) { return same_object(label, object); };
      if (std::ranges::any_of(known, same)) {
        room.known.push_back(std::move(object));
      } else if (std::ranges::none_of(suggestions.labels, same) &&
                 static_cast<int>(room.labels.size()) < options.per_room) {
        suggestions.labels.push_back(object);
        room.labels.push_back(std::move(object));
      }
    }
  }
  return suggestions;
}

std::string label_suggestions_text(const LabelSuggestions& suggestions) {
  std::string text =
      "# fmloc labels suggest: candidate object labels from a language model. They are not grounded in\n"
      "# any place: add them to a map (fmloc map add-labels MAP FILE) and study them with fmloc landmarks\n"
      "# learn before trusting them.\n";
  text += "# server: " + printable(suggestions.server) + "\n";
  for (const SuggestedRoom& room : suggestions.rooms)
    text += fmt::format("# prompt ({}): {}\n", printable(room.room), printable(room.prompt));
  for (const SuggestedRoom& room : suggestions.rooms) {
    text += fmt::format("\n# {}: {} new", printable(room.room), room.labels.size());
    if (!room.known.empty()) {
      text += "; known already:";
      for (const std::string& label : room.known) text += " " + label + (&label == &room.known.back() ? "" : ",");
    }
    text += "\n";
    for (const std::string& label : room.labels) text += label + "\n";
  }
  return text;
}

}  // namespace fmloc
