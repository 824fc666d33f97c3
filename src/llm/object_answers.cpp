#include "llm/object_answers.hpp"

#include <algorithm>
#include <cctype>

#include "io/text.hpp"
#include "llm/room_answers.hpp"

namespace fmloc {
namespace {

std::string_view trim(std::string_view s) { return trimmed(s, " \t\r\f\v"); }

// The item without a leading list marker: "1.", "12)", "-", "*", "•", and "and " / "or ".
std::string_view without_marker(std::string_view item) {
  item = trim(item);
  std::size_t digits = 0;
  while (digits < item.size() && std::isdigit(static_cast<unsigned char>(item[digits]))) ++digits;
  if (digits > 0 && digits < item.size() && (item[digits] == '.' || item[digits] == ')')) item = trim(item.substr(digits + 1));
  for (const std::string_view bullet : {"-", "*", "\xE2\x80\xA2"})
    if (item.starts_with(bullet)) item = trim(item.substr(bullet.size()));
  for (const std::string_view word : {"and ", "or ", "And ", "Or "})
    if (item.starts_with(word)) item = trim(item.substr(word.size()));
  return item;
}

}  // namespace

std::vector<std::string> parse_object_list(std::string_view answer) {
  std::vector<std::string> objects;
  for (std::size_t start = 0; start <= answer.size();) {
    const std::size_t end = std::min(answer.find('\n', start), answer.size());
    const std::string_view line = trim(answer.substr(start, end - start));
    start = end + 1;
    if (line.empty()) {
      if (!objects.empty()) break;  // the list is over
      continue;
    }
    if (line.ends_with(':')) continue;  // an introduction
    for (std::size_t from = 0; from <= line.size();) {
      const std::size_t to = std::min(line.find_first_of(",;", from), line.size());
      if (std::optional<std::string> object = parse_room_answer(without_marker(line.substr(from, to - from))))
        objects.push_back(std::move(*object));
      from = to + 1;
    }
  }
  return objects;
}

bool same_object(std::string_view a, std::string_view b) {
  if (a.size() > b.size()) std::swap(a, b);
  if (!b.starts_with(a)) return false;
  const std::string_view rest = b.substr(a.size());
  return rest.empty() || rest == "s" || rest == "es";
}

std::vector<std::string> ranked_objects(std::span<const std::string> answers) {
  struct Counted {
    std::string object;
    int answers;
  };
  std::vector<Counted> counted;
  for (const std::string& answer : answers) {
    std::vector<std::string> named;
    for (std::string& object : parse_object_list(answer))
      if (std::ranges::none_of(named, [&](const std::string& n) { return same_object(n, object); }))
        named.push_back(std::move(object));
    for (std::string& object : named) {
      const auto known = std::ranges::find_if(counted, [&](const Counted& c) { return same_object(c.object, object); });
      if (known != counted.end()) ++known->answers;
      else counted.push_back({std::move(object), 1});
    }
  }
  std::ranges::stable_sort(counted, std::greater{}, &Counted::answers);
  std::vector<std::string> objects;
  for (Counted& c : counted) objects.push_back(std::move(c.object));
  return objects;
}

}  // namespace fmloc
