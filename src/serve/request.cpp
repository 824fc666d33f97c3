// fmloc serve's own request parsing (request.hpp).
#include "serve/request.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

#include "fmloc/options.hpp"
#include "fmloc/core.hpp"

namespace fmloc::serve {
namespace {

// A JSON value as an OptionValue: null unsets.
OptionValue value_of_json(const nlohmann::json& v) {
  if (v.is_null()) return std::monostate{};
  if (v.is_boolean()) return v.get<bool>();
  if (v.is_number_integer()) return v.get<std::int64_t>();
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) return v.get<std::string>();
  throw BadRequest("must be a number, a text, true, false or null");
}

// Sets the row's field, naming it in the error for a value of the wrong type or out of range.
template <class Options>
void set_checked(const OptionRow<Options>& row, Options& options, const OptionValue& value, std::string_view what) {
  try {
    if (row.optional || !std::holds_alternative<std::monostate>(value)) row.set(options, value);
    else throw Error("must not be null");
    if (row.check)
      if (const std::string why = row.check(row.get(options)); !why.empty()) throw Error(why);
  } catch (const Error& e) {
    throw BadRequest(fmt::format("{} {}: {}", what, row.field, printable(e.what())));
  }
}

template <class Options>
const OptionRow<Options>* row_named(std::string_view field) {
  for (const auto& row : option_table<Options>().rows)
    if (row.field == field) return &row;
  return nullptr;
}

// Refuses a name not in the allow-list and a repeated one.
void check_names(const Parameters& parameters, std::span<const std::string_view> allowed) {
  std::set<std::string> seen;
  for (const auto& [name, text] : parameters) {
    if (std::ranges::find(allowed, name) == allowed.end())
      throw BadRequest(fmt::format("unknown parameter {} (allowed: {})", printable(name), fmt::join(allowed, ", ")));
    if (!seen.insert(name).second) throw BadRequest(fmt::format("parameter {} given twice", name));
  }
}

// Sets the field the parameter names (a row of the options' table) from its text.
template <class Options>
void apply_parameter(Options& options, const std::string& name, const std::string& text) {
  const OptionRow<Options>& row = *row_named<Options>(name);
  OptionValue value;
  try {
    value = value_of_text(row.type, text);
  } catch (const BadRequest& e) {
    throw BadRequest(fmt::format("parameter {}: {}, not '{}'", name, e.what(), printable(text)));
  }
  set_checked(row, options, value, "parameter");
}

}  // namespace

LocalizerOptions with_parameters(LocalizerOptions options, const Parameters& parameters) {
  check_names(parameters, kLocalizeParameters);
  for (const auto& [name, text] : parameters) apply_parameter(options, name, text);
  if (options.mode == MatchMode::Joint)
    throw BadRequest("parameter mode: joint normalizes over a trajectory's frames; POST /v1/trajectories");
  return options;
}

SearchRequest parse_search_request(const Parameters& parameters) {
  check_names(parameters, kSearchParameters);
  SearchRequest request;
  bool has_text = false;
  for (const auto& [name, text] : parameters)
    if (name == "q") {
      request.text = search_text(text);
      has_text = true;
    } else {
      apply_parameter(request.options, name, text);
    }
  if (!has_text) throw BadRequest("parameter q is missing: the text to search for");
  return request;
}

TrajectoryRequest parse_trajectory_request(std::string_view body, MatchMode default_mode) {
  TrajectoryRequest request{.mode = default_mode};
  if (body.find_first_not_of(" \t\r\n") == std::string_view::npos) return request;
  const nlohmann::json json = nlohmann::json::parse(body, nullptr, false);
  if (json.is_discarded()) throw BadRequest("the body is not JSON");
  if (!json.is_object()) throw BadRequest("the body must be a JSON object");
  for (const auto& [key, value] : json.items()) {
    if (key == "mode") {
      if (!value.is_string()) throw BadRequest("field mode: must be a text");
      try {
        request.mode = parse_match_mode(value.get<std::string>());
      } catch (const Error& e) {
        throw BadRequest(fmt::format("field mode: {}", printable(e.what())));
      }
      continue;
    }
    const OptionRow<TrajectoryOptions>* row = row_named<TrajectoryOptions>(key);
    if (!row) throw BadRequest(fmt::format("unknown field {} (allowed: mode, filter, filter_motion_m, filter_temperature)",
                                           printable(key)));
    OptionValue v;
    try {
      v = value_of_json(value);
    } catch (const BadRequest& e) {
      throw BadRequest(fmt::format("field {}: {}", key, e.what()));
    }
    set_checked(*row, request.options, v, "field");
  }
  return request;
}

}  // namespace fmloc::serve
