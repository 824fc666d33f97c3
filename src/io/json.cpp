#include "io/json.hpp"

#include <fmt/format.h>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

struct TooDeep {};

nlohmann::json parse_limited(std::string_view text) {
  return nlohmann::json::parse(text, [](int depth, nlohmann::json::parse_event_t, const nlohmann::json&) {
    if (depth > kMaxJsonDepth) throw TooDeep{};
    return true;
  });
}

}  // namespace

nlohmann::json parse_json(std::string_view text, const std::string& source) {
  try {
    return parse_limited(text);
  } catch (const TooDeep&) {
    throw Error(fmt::format("{}: JSON nested deeper than {} levels", source, kMaxJsonDepth));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: invalid JSON: {}", source, e.what()));
  }
}

nlohmann::json parse_json_or_discarded(std::string_view text) {
  try {
    return parse_limited(text);
  } catch (const TooDeep&) {
  } catch (const nlohmann::json::exception&) {
  }
  return nlohmann::json(nlohmann::json::value_t::discarded);
}

std::string json_summary(const nlohmann::json& value) {
  if (value.is_array()) return fmt::format("an array of {} values", value.size());
  if (value.is_object()) return fmt::format("an object of {} keys", value.size());
  if (value.is_string()) {
    std::string text = value.get<std::string>();
    const bool cut = text.size() > 80;
    if (cut) text.resize(80);
    // dump() escapes control characters and quotes; invalid UTF-8 becomes U+FFFD.
    std::string quoted = nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return cut ? quoted + "..." : quoted;
  }
  return value.dump();  // a number, bool or null: no recursion
}

}  // namespace fmloc
