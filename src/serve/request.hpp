#pragma once
// What fmloc serve reads from requests itself, before any of it reaches the API: query parameters
// from an allow-list (named as the options tables' fields), the JSON body of a new trajectory, the
// percent-encoded path segments, the seq of a frame and the text of a search. Every refusal is a BadRequest, whose
// message is one line that names the parameter or field.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fmloc/core.hpp"
#include "fmloc/fmloc.hpp"
#include "fmloc/options.hpp"

namespace fmloc::serve {

class BadRequest : public Error {
 public:
  using Error::Error;
};

// POST /v1/localize's parameters, LocalizerOptions fields. Joint matching needs a trajectory (its
// normalizer spans the frames), so a single frame refuses mode=joint.
inline constexpr std::string_view kLocalizeParameters[] = {"mode",          "top_n",        "min_score",     "top_k",
                                                           "theta",         "landmark_rule", "landmark_empty"};

using Parameters = std::vector<std::pair<std::string, std::string>>;

// The options with the parameters applied; throws BadRequest for a name not in the allow-list, a
// repeated one, or a value that does not parse or is out of range.
LocalizerOptions with_parameters(LocalizerOptions options, const Parameters& parameters);

// GET /v1/search's parameters: q, the text, and SearchOptions fields. The prompt stays the map's.
inline constexpr std::string_view kSearchParameters[] = {"q", "by", "top", "room_frames", "label_scores"};
struct SearchRequest {
  std::string text;
  SearchOptions options;
};
// Throws BadRequest as with_parameters does, and for a missing q or one search_text refuses.
SearchRequest parse_search_request(const Parameters& parameters);

// q's text as searched: one line of 1 to kMaxSearchText bytes, not only spaces, no control
// characters; throws BadRequest "parameter q: ..." otherwise.
inline constexpr std::size_t kMaxSearchText = 1000;
std::string search_text(std::string_view q);

// POST /v1/trajectories' body: a JSON object of TrajectoryOptions fields (filter, filter_motion_m,
// filter_temperature) and mode; null unsets an optional field. An empty body takes the defaults.
struct TrajectoryRequest {
  TrajectoryOptions options;
  MatchMode mode = MatchMode::Semantic;
};
TrajectoryRequest parse_trajectory_request(std::string_view body, MatchMode default_mode);

// A query parameter's text as an option of the type takes it: the whole text, no spaces or '+'
// (integers and numbers by std::from_chars), true or false; throws BadRequest "must be ...".
OptionValue value_of_text(OptionType type, const std::string& text);

// A path segment's %XX escapes decoded (%2F too: a frame's name may have folders); nullopt for a
// bad escape or a NUL.
std::optional<std::string> percent_decode(std::string_view segment);

// A frame's seq: decimal digits, at most 18 of them; throws BadRequest otherwise.
std::uint64_t parse_seq(std::string_view text);

}  // namespace fmloc::serve
