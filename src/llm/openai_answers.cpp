#include "llm/openai_answers.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "fmloc/core.hpp"
#include "io/json.hpp"

namespace fmloc::openai {

using json = nlohmann::json;

namespace {

[[noreturn]] void malformed(const std::string& where, std::string_view problem) {
  throw Error(fmt::format("{} answered with malformed JSON: {}", where, problem));
}

}  // namespace

json parse_answer(const std::string& where, std::string_view body) {
  json answer = parse_json_or_discarded(body);
  if (answer.is_discarded()) malformed(where, "not JSON");
  if (!answer.is_object()) malformed(where, "not a JSON object");
  return answer;
}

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

std::vector<std::string> parse_model_ids(const json& answer, const std::string& where) {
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

}  // namespace fmloc::openai
