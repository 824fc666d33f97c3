#include "llm/room_answers.hpp"

#include <algorithm>
#include <cctype>

#include "io/text.hpp"

namespace fmloc {

namespace {

constexpr std::size_t kMaxWords = 4;
constexpr std::size_t kMaxChars = 40;

// Control characters (a terminal's escape sequences among them) separate words like spaces: a
// server's answer never puts one into a room label.
bool is_space(char c) { return c == ' ' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }

// Letters and digits, and any byte of a UTF-8 sequence (a non-ASCII letter is kept whole).
bool is_word_char(char c) {
  const auto u = static_cast<unsigned char>(c);
  return u >= 0x80 || (u >= '0' && u <= '9') || (u >= 'a' && u <= 'z') || (u >= 'A' && u <= 'Z');
}

}  // namespace

std::optional<std::string> parse_room_answer(std::string_view answer) {
  // Leading quotes, punctuation and space would otherwise end the first clause before it starts.
  const auto first = std::find_if(answer.begin(), answer.end(), is_word_char);
  answer.remove_prefix(first - answer.begin());
  answer = answer.substr(0, answer.find_first_of("\n\r.,;:!?()"));

  std::vector<std::string> words;
  std::string word;
  for (const char c : answer) {
    if (is_space(c)) {
      if (!word.empty()) words.push_back(std::move(word));
      word.clear();
    } else {
      word += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  if (!word.empty()) words.push_back(std::move(word));
  // Trailing quotes and punctuation ("kitchen\"", "office -").
  while (!words.empty()) {
    std::string& last = words.back();
    while (!last.empty() && !is_word_char(last.back())) last.pop_back();
    if (!last.empty()) break;
    words.pop_back();
  }
  if (!words.empty() && (words[0] == "a" || words[0] == "an" || words[0] == "the")) words.erase(words.begin());
  if (words.empty() || words.size() > kMaxWords) return std::nullopt;

  std::string room = words[0];
  for (std::size_t w = 1; w < words.size(); ++w) room += " " + words[w];
  if (room.size() > kMaxChars) return std::nullopt;
  return valid_utf8(room);
}

std::vector<std::string> room_candidates(std::span<const std::string> answers) {
  std::vector<std::string> rooms;
  for (const std::string& answer : answers) {
    std::optional<std::string> room = parse_room_answer(answer);
    if (room && std::find(rooms.begin(), rooms.end(), *room) == rooms.end()) rooms.push_back(std::move(*room));
  }
  return rooms;
}

}  // namespace fmloc
