#include "llm/llm_room_proposer.hpp"

#include <algorithm>

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "fmloc/core.hpp"
#include "io/log.hpp"
#include "io/parallel.hpp"
#include "llm/room_answers.hpp"

namespace fmloc {

std::string_view llm_api_name(LlmApi api) { return api == LlmApi::Chat ? "chat" : "completions"; }

LlmApi parse_llm_api(std::string_view name) {
  if (name == "completions") return LlmApi::Completions;
  if (name == "chat") return LlmApi::Chat;
  throw Error(fmt::format("language-model API \"{}\": expected \"completions\" or \"chat\"", name));
}

namespace {

const LlmRoomProposerOptions& checked(const LlmRoomProposerOptions& options) {
  const auto check = [&](bool ok, const std::string& what) {
    if (!ok) throw Error(fmt::format("language model at {}: {}", options.base_url, what));
  };
  check(!options.model.empty(), "no model named");
  check(options.samples >= 1, fmt::format("samples must be at least 1, not {}", options.samples));
  check(options.temperature >= 0, fmt::format("temperature must not be negative, not {}", options.temperature));
  check(options.max_tokens >= 1, fmt::format("max_tokens must be at least 1, not {}", options.max_tokens));
  return options;
}

}  // namespace

LlmRoomProposer::LlmRoomProposer(LlmRoomProposerOptions options, AnswerCache* cache, RoomProposer* fallback)
    : options_(checked(options)), client_(options_.base_url, options_.http, cache), fallback_(fallback) {}

std::string LlmRoomProposer::identity() const {
  std::string identity = fmt::format(
      "openai-compatible {} {} model {} samples {} temperature {} max_tokens {} seed {} stop {}",
      llm_api_name(options_.api), client_.base_url(), options_.model, options_.samples, options_.temperature,
      options_.max_tokens, options_.seed, nlohmann::json(options_.stop).dump());
  if (fallback_) identity += "; fallback: " + fallback_->identity();
  return identity;
}

std::vector<std::vector<std::string>> LlmRoomProposer::propose(std::span<const RoomRequest> requests) {
  const SamplingOptions sampling{.n = options_.samples, .temperature = options_.temperature,
                                 .max_tokens = options_.max_tokens, .stop = options_.stop, .seed = options_.seed};
  // Each distinct prompt is asked once: images with the same top objects share the answers, and
  // two equal requests in flight at once would both miss the cache.
  std::vector<std::string> prompts;
  std::vector<std::size_t> prompt_of(requests.size());
  for (std::size_t i = 0; i < requests.size(); ++i) {
    const auto it = std::ranges::find(prompts, requests[i].prompt);
    prompt_of[i] = static_cast<std::size_t>(it - prompts.begin());
    if (it == prompts.end()) prompts.push_back(requests[i].prompt);
  }
  std::vector<std::vector<std::string>> prompt_rooms(prompts.size());
  parallel_for(static_cast<int>(prompts.size()), [&](int p) {
    const std::vector<std::string> answers = options_.api == LlmApi::Chat
                                                 ? client_.chat(options_.model, prompts[p], sampling)
                                                 : client_.completions(options_.model, prompts[p], sampling);
    prompt_rooms[p] = room_candidates(answers);
  }, options_.http.max_in_flight);
  std::vector<std::vector<std::string>> rooms(requests.size());
  for (std::size_t i = 0; i < requests.size(); ++i) rooms[i] = prompt_rooms[prompt_of[i]];

  std::vector<RoomRequest> unanswered;
  std::vector<std::size_t> unanswered_at;
  for (std::size_t i = 0; i < requests.size(); ++i) {
    if (!rooms[i].empty()) continue;
    log_warning(fmt::format("{} at {} named no room in its answers to \"{}\"; {}", options_.model, client_.base_url(),
                            requests[i].prompt, fallback_ ? "asking the fallback proposer" : "no room candidates"));
    unanswered.push_back(requests[i]);
    unanswered_at.push_back(i);
  }
  if (fallback_ && !unanswered.empty()) {
    std::vector<std::vector<std::string>> fallback_rooms = fallback_->propose(unanswered);
    for (std::size_t u = 0; u < unanswered.size(); ++u) rooms[unanswered_at[u]] = std::move(fallback_rooms.at(u));
  }
  return rooms;
}

}  // namespace fmloc
