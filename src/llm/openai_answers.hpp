#pragma once
// The answers of an OpenAI-API server, which fmloc does not trust, parsed into what the client
// returns. Each throws fmloc::Error "<where> answered with malformed JSON: ..." for an answer that
// is not of the form asked for; `where` is the URL asked.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc::openai {

// The answer as a JSON object (parsed depth-limited).
nlohmann::json parse_answer(const std::string& where, std::string_view body);

// choices[].text (completions) or choices[].message.content (chat), in the order of their index.
std::vector<std::string> parse_choices(const nlohmann::json& answer, bool chat, const std::string& where);

// data[].embedding by data[].index, count of them, each scaled to unit length.
std::vector<std::vector<float>> parse_embeddings(const nlohmann::json& answer, std::size_t count,
                                                 const std::string& where);

// data[].id of GET /v1/models.
std::vector<std::string> parse_model_ids(const nlohmann::json& answer, const std::string& where);

}  // namespace fmloc::openai
