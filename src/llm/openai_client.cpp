#include "llm/openai_client.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <utility>

#include "fmloc/core.hpp"
#include "io/parallel.hpp"
#include "io/sha256.hpp"
#include "llm/openai_answers.hpp"

namespace fmloc {

namespace {

using json = nlohmann::json;
using namespace openai;

// Texts per embeddings request: servers limit a batch (llama-server by its context, OpenAI to 2048).
constexpr std::size_t kEmbeddingBatch = 64;

// Asks the server, or the cache first: parse turns an answer into the result, and only an answer it
// accepts is cached. A cached answer it rejects (a damaged cache) is asked for again.
template <typename Parse>
auto ask(HttpClient& http, AnswerCache* cache, const std::string& path, const json& body, const std::string& model,
         Parse parse) {
  const std::string where = http.base_url() + path;
  // Invalid UTF-8 in a prompt is replaced rather than thrown on.
  const std::string text = body.dump(-1, ' ', false, json::error_handler_t::replace);
  const std::string key = answer_cache_key(http.base_url(), path, text);
  if (cache) {
    if (const std::optional<std::string> cached = cache->get(key)) {
      try {
        return parse(parse_answer(where, *cached), where);
      } catch (const Error&) {
      }
    }
  }
  const std::string answer = http.post_json(path, text, model);
  auto result = parse(parse_answer(where, answer), where);
  if (cache) cache->put(key, answer);
  return result;
}

}  // namespace

std::string answer_cache_key(std::string_view base_url, std::string_view path, std::string_view body) {
  std::string text;
  text.append(base_url).append("\n").append(path).append("\n").append(body);
  return sha256_hex(text);
}

OpenAiClient::OpenAiClient(std::string_view base_url, HttpOptions options, AnswerCache* cache)
    : http_(base_url, options), cache_(cache) {}

std::vector<std::string> OpenAiClient::sample(const std::string& path, const std::string& model,
                                              const std::string& prompt, const SamplingOptions& sampling) {
  if (sampling.n < 1) throw Error(fmt::format("{}{}: asked for {} completions", base_url(), path, sampling.n));
  const bool chat = path == "/v1/chat/completions";
  const auto body = [&](int n, std::int64_t seed) {
    json request{{"model", model}, {"n", n}, {"temperature", sampling.temperature},
                 {"max_tokens", sampling.max_tokens}, {"seed", seed}};
    if (chat) request["messages"] = json::array({{{"role", "user"}, {"content", prompt}}});
    else request["prompt"] = prompt;
    if (!sampling.stop.empty()) request["stop"] = sampling.stop;
    return request;
  };
  const auto parse = [chat](const json& answer, const std::string& where) {
    return parse_choices(answer, chat, where);
  };

  std::vector<std::string> texts = ask(http_, cache_, path, body(sampling.n, sampling.seed), model, parse);
  for (int k = static_cast<int>(texts.size()); k < sampling.n; ++k)
    texts.push_back(ask(http_, cache_, path, body(1, sampling.seed + k), model, parse).front());
  texts.resize(sampling.n);
  return texts;
}

std::vector<std::string> OpenAiClient::completions(const std::string& model, const std::string& prompt,
                                                   const SamplingOptions& sampling) {
  return sample("/v1/completions", model, prompt, sampling);
}

std::vector<std::string> OpenAiClient::chat(const std::string& model, const std::string& prompt,
                                            const SamplingOptions& sampling) {
  return sample("/v1/chat/completions", model, prompt, sampling);
}

std::vector<std::vector<float>> OpenAiClient::embeddings(const std::string& model, std::span<const std::string> texts) {
  const std::string path = "/v1/embeddings";
  std::vector<std::vector<float>> vectors(texts.size());
  const std::size_t batches = (texts.size() + kEmbeddingBatch - 1) / kEmbeddingBatch;
  parallel_for(static_cast<int>(batches), [&](int b) {
    const std::span<const std::string> batch =
        texts.subspan(b * kEmbeddingBatch, std::min(kEmbeddingBatch, texts.size() - b * kEmbeddingBatch));
    const json body{{"model", model}, {"input", std::vector<std::string>(batch.begin(), batch.end())}};
    const auto parse = [&](const json& answer, const std::string& where) {
      return parse_embeddings(answer, batch.size(), where);
    };
    std::vector<std::vector<float>> got = ask(http_, cache_, path, body, model, parse);
    std::move(got.begin(), got.end(), vectors.begin() + b * kEmbeddingBatch);
  }, options().max_in_flight);
  for (std::size_t i = 1; i < vectors.size(); ++i)
    if (vectors[i].size() != vectors[0].size())
      throw Error(fmt::format("{}{}: embeddings of {} and {} values for one model", base_url(), path,
                              vectors[0].size(), vectors[i].size()));
  return vectors;
}

std::vector<std::string> OpenAiClient::models() {
  const std::string where = base_url() + "/v1/models";
  return parse_model_ids(parse_answer(where, http_.get("/v1/models")), where);
}

}  // namespace fmloc
