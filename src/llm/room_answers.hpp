#pragma once
// Room labels from a language model's completions of the room prompt ("... this place is most
// probably a "): the model may go on after the room, add an article, capitalize or ramble.
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

// The room an answer names: its first line and first clause only (up to . , ; : ! ? or a
// parenthesis), surrounding punctuation and quotes and a leading "a", "an" or "the" stripped,
// lower-cased, whitespace collapsed. Absent for an empty answer or one too long to be a room label
// (more than 4 words or 40 characters).
std::optional<std::string> parse_room_answer(std::string_view answer);

// The rooms of several answers, distinct, in the order first seen.
std::vector<std::string> room_candidates(std::span<const std::string> answers);

}  // namespace fmloc
