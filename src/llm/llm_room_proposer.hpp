#pragma once
// The paper's room proposer (section III-A): a language model completes the room prompt several
// times, and the distinct rooms its answers name are the candidates CLIP grounds in the image. Any
// OpenAI-compatible server will do: llama-server, Ollama, vLLM, OpenAI.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "descriptor/room_proposer.hpp"
#include "llm/http_client.hpp"
#include "llm/openai_client.hpp"

namespace fmloc {

enum class LlmApi {
  Completions,  // POST /v1/completions: the prompt is continued, as GPT-3 was asked in the paper
  Chat,         // POST /v1/chat/completions: the prompt is the one user message
};

// "completions" or "chat".
std::string_view llm_api_name(LlmApi api);
// Throws fmloc::Error for anything but "completions" or "chat".
LlmApi parse_llm_api(std::string_view name);

struct LlmRoomProposerOptions {
  std::string base_url;  // http://host:port, a trailing /v1 allowed
  std::string model;
  LlmApi api = LlmApi::Completions;
  int samples = 5;  // completions per prompt
  double temperature = 0.7;
  int max_tokens = 8;
  std::vector<std::string> stop{"\n", "."};
  std::int64_t seed = 0;
  HttpOptions http;  // timeouts, retries, requests in flight
};

class LlmRoomProposer : public RoomProposer {
 public:
  // cache (answers kept between runs) and fallback (asked about the prompts none of whose answers
  // names a room, e.g. a VocabularyRoomProposer) may be null; given, they must outlive the
  // proposer. Throws fmloc::Error for options out of range.
  LlmRoomProposer(LlmRoomProposerOptions options, AnswerCache* cache = nullptr, RoomProposer* fallback = nullptr);

  // "openai-compatible completions http://host:port model NAME samples 5 temperature 0.7
  // max_tokens 8 seed 0 stop [...]", and the fallback's identity when there is one.
  std::string identity() const override;
  // One request per prompt, up to options.http.max_in_flight at once. The rooms of a prompt whose
  // answers name none come from the fallback, with a warning (fmloc/core.hpp), or are empty.
  std::vector<std::vector<std::string>> propose(std::span<const RoomRequest> requests) override;

 private:
  LlmRoomProposerOptions options_;
  OpenAiClient client_;
  RoomProposer* fallback_;
};

}  // namespace fmloc
