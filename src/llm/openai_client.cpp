#include "llm/openai_client.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "fmloc/error.hpp"
#include "io/json.hpp"
#include "io/parallel.hpp"
#include "io/sha256.hpp"

namespace fmloc {

namespace {

using json = nlohmann::json;

// Texts per embeddings request: servers limit a batch (llama-server by its context, OpenAI to 2048).
constexpr std::size_t kEmbeddingBatch = 64;

[[noreturn]] void malformed(const std::string& where, std::string_view problem) {
  throw Error(fmt::format("{} answered with malformed JSON: {}", where, problem));
}

json parse_answer(const std::string& where, const std::string& body) {
  json answer = parse_json_or_discarded(body);
  if (answer.is_discarded()) malformed(where, "not JSON");
  if (!answer.is_object()) malformed(where, "not a JSON object");
  return answer;
}

// choices[].text (completions) or choices[].message.content (chat), in the order of their index.
std::vector<std::string> parse_choices(const json& answer, bool chat, const std::string& where) {
  const auto choices = answer.find("choices");
  if (choices == answer.end() || !choices->is_array() || choices->empty()) malformed(where, "no \"choices\"");
  std::vector<std::pair<std::int64_t, std::string>> indexed;
  for (std::size_t i = 0; i < choices->size(); ++i) {
    const json& choice = (*choices)[i];
    if (!choice.is_object()) malformed(where, fmt::format("choices[{}] is not an object", i));
    std::int64_t index = static_cast<std::int64_t>(i);
    if (choice.contains("index")) {
      if (!choice["index"].is_number_integer()) malformed(where, fmt::format("choices[{}].index is not a number", i));
      index = choice["index"].get<std::int64_t>();
    }
    const json* text = nullptr;
    if (chat) {
      const auto message = choice.find("message");
      if (message == choice.end() || !message->is_object())
        malformed(where, fmt::format("choices[{}] has no \"message\"", i));
      const auto content = message->find("content");
      if (content != message->end() && content->is_string()) text = &*content;
      else if (content == message->end() || !content->is_null())  // null: the model said nothing
        malformed(where, fmt::format("choices[{}].message.content is not text", i));
    } else {
      const auto found = choice.find("text");
      if (found == choice.end() || !found->is_string())
        malformed(where, fmt::format("choices[{}].text is not text", i));
      text = &*found;
    }
    indexed.emplace_back(index, text ? text->get<std::string>() : std::string());
  }
  std::stable_sort(indexed.begin(), indexed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> texts;
  for (auto& [index, text] : indexed) texts.push_back(std::move(text));
  return texts;
}

// data[].embedding by data[].index, each scaled to unit length.
std::vector<std::vector<float>> parse_embeddings(const json& answer, std::size_t count, const std::string& where) {
  const auto data = answer.find("data");
  if (data == answer.end() || !data->is_array()) malformed(where, "no \"data\"");
  if (data->size() != count) malformed(where, fmt::format("{} embeddings for {} texts", data->size(), count));
  std::vector<std::vector<float>> vectors(count);
  for (std::size_t i = 0; i < count; ++i) {
    const json& item = (*data)[i];
    if (!item.is_object() || !item.contains("index") || !item["index"].is_number_integer())
      malformed(where, fmt::format("data[{}] has no index", i));
    const std::int64_t index = item["index"].get<std::int64_t>();
    if (index < 0 || index >= static_cast<std::int64_t>(count) || !vectors[index].empty())
      malformed(where, fmt::format("data[{}].index {} is out of range or repeated", i, index));
    const auto embedding = item.find("embedding");
    if (embedding == item.end() || !embedding->is_array() || embedding->empty())
      malformed(where, fmt::format("data[{}] has no \"embedding\"", i));
    std::vector<float> vector;
    double squares = 0;
    for (const json& value : *embedding) {
      if (!value.is_number()) malformed(where, fmt::format("data[{}].embedding holds a non-number", i));
      vector.push_back(value.get<float>());
      squares += static_cast<double>(vector.back()) * vector.back();
    }
    if (!(squares > 0) || !std::isfinite(squares))
      throw Error(fmt::format("{}: the embedding of input {} has no direction (zero or not finite)", where, index));
    const float scale = static_cast<float>(1 / std::sqrt(squares));
    for (float& value : vector) value *= scale;
    vectors[index] = std::move(vector);
  }
  return vectors;
}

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
  const json answer = parse_answer(where, http_.get("/v1/models"));
  const auto data = answer.find("data");
  if (data == answer.end() || !data->is_array()) malformed(where, "no \"data\"");
  std::vector<std::string> ids;
  for (const json& model : *data) {
    if (!model.is_object() || !model.contains("id") || !model["id"].is_string())
      malformed(where, "a model without an id");
    ids.push_back(model["id"].get<std::string>());
  }
  return ids;
}

}  // namespace fmloc
