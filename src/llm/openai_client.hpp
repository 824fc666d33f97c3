#pragma once
// The OpenAI API as llama-server, Ollama, vLLM and OpenAI serve it: text completions, chat
// completions and embeddings. Each request body is canonical JSON (keys sorted), so that a cache can
// keep the answer under a key derived from the request, and a second run asks the server nothing.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "llm/http_client.hpp"

namespace fmloc {

// Where answers are kept between runs (a map file implements it). Called from several threads at
// once.
class AnswerCache {
 public:
  virtual ~AnswerCache() = default;
  virtual std::optional<std::string> get(const std::string& key) = 0;
  virtual void put(const std::string& key, const std::string& value) = 0;
};

// The sha256 hex of base_url + "\n" + path + "\n" + body: the key a request's answer is cached
// under. The API key is no part of it.
std::string answer_cache_key(std::string_view base_url, std::string_view path, std::string_view body);

struct SamplingOptions {
  int n = 1;                      // completions wanted
  double temperature = 0.7;
  int max_tokens = 8;
  std::vector<std::string> stop;  // not sent when empty
  std::int64_t seed = 0;          // sample k of a server that ignores n is asked with seed + k
};

class OpenAiClient {
 public:
  // cache may be null; when given it must outlive the client. Throws fmloc::Error for a URL or
  // options HttpClient rejects.
  OpenAiClient(std::string_view base_url, HttpOptions options = {}, AnswerCache* cache = nullptr);

  const std::string& base_url() const { return http_.base_url(); }
  const HttpOptions& options() const { return http_.options(); }

  // POST /v1/completions: sampling.n texts, in the order of the choices' index. A server that
  // returns fewer (Ollama, older llama-server ignore n) is asked again for each missing sample k,
  // with n = 1 and seed + k.
  std::vector<std::string> completions(const std::string& model, const std::string& prompt,
                                       const SamplingOptions& sampling);
  // POST /v1/chat/completions with the prompt as the one user message; otherwise as completions().
  std::vector<std::string> chat(const std::string& model, const std::string& prompt, const SamplingOptions& sampling);
  // POST /v1/embeddings: a unit vector per text, in text order, all of one dimension. Long lists
  // go in batches, up to max_in_flight at once.
  std::vector<std::vector<float>> embeddings(const std::string& model, std::span<const std::string> texts);
  // GET /v1/models: the ids of the models the server offers.
  std::vector<std::string> models();

 private:
  std::vector<std::string> sample(const std::string& path, const std::string& model, const std::string& prompt,
                                  const SamplingOptions& sampling);

  HttpClient http_;
  AnswerCache* cache_;
};

}  // namespace fmloc
