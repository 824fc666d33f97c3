#pragma once
// JSON from files and servers, which fmloc does not trust: parsed with a depth limit, so that a
// million nested '[' cannot exhaust the stack of whatever walks the value later, and described in
// messages without dumping it (nlohmann's dump() recurses, and a value may be huge).
#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace fmloc {

inline constexpr int kMaxJsonDepth = 64;

// Throws fmloc::Error "<source>: ..." for text that is not JSON or nests deeper than kMaxJsonDepth.
nlohmann::json parse_json(std::string_view text, const std::string& source);
// The same without throwing: a discarded value (is_discarded()) for either.
nlohmann::json parse_json_or_discarded(std::string_view text);

// A value for a message: a scalar as JSON (a string cut after 80 characters, control characters
// escaped), a container by its kind and size ("an array of 3 values").
std::string json_summary(const nlohmann::json& value);

}  // namespace fmloc
