#pragma once
// Object labels from a language model's answers to "list the objects found in a {room}": a
// comma-separated line, a numbered or bulleted list, with a sentence before it or after it.
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

// The objects one answer lists, in its order, each normalized as parse_room_answer normalizes a
// room (first clause, articles and punctuation gone, lower case, at most 4 words). The list is the
// answer's first block of lines that name objects: a line ending in ':' ("Here are ten objects:")
// is an introduction, and a blank line after the list ends it. Items are separated by newlines,
// commas and semicolons; a leading number ("1.", "2)"), bullet or "and" is dropped.
std::vector<std::string> parse_object_list(std::string_view answer);

// Whether two labels name the same object: equal, or one the other's plural (+"s", +"es").
bool same_object(std::string_view a, std::string_view b);

// The objects of several answers, each once (as same_object tells), those more answers name
// first, equal counts in the order first seen.
std::vector<std::string> ranked_objects(std::span<const std::string> answers);

}  // namespace fmloc
