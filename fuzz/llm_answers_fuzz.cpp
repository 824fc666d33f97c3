// What language-model and embedding servers answer (llm/openai_answers.hpp) and the room labels
// read from completions (llm/room_answers.hpp): the input is a response body, parsed as each kind
// of answer. Embeddings must come out as finite unit vectors; a room label must be a short,
// lower-case, printable UTF-8 text.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "io/text.hpp"
#include "llm/openai_answers.hpp"
#include "llm/room_answers.hpp"

namespace {

using namespace fmloc;

void check_room(std::string_view answer) {
  const std::optional<std::string> room = parse_room_answer(answer);
  if (!room) return;
  FUZZ_CHECK(!room->empty() && room->front() != ' ' && room->back() != ' ');
  FUZZ_CHECK(valid_utf8(*room) == *room);
  int words = 1;
  for (const char c : *room) {
    FUZZ_CHECK(static_cast<unsigned char>(c) >= 0x20 && c != 0x7f && !(c >= 'A' && c <= 'Z'));
    words += c == ' ';
  }
  FUZZ_CHECK(words <= 4);
}

void check_rooms(const std::vector<std::string>& answers) {
  for (const std::string& answer : answers) check_room(answer);
  const std::vector<std::string> rooms = room_candidates(answers);
  for (std::size_t i = 0; i < rooms.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) FUZZ_CHECK(rooms[i] != rooms[j]);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string where = "http://127.0.0.1:8080/v1/x";
  const std::string_view body = fuzz::as_text(data, size);
  check_room(body);
  return fuzz::run([&] {
    const nlohmann::json answer = openai::parse_answer(where, body);
    FUZZ_CHECK(answer.is_object());
    for (const bool chat : {false, true})
      fuzz::run([&] { check_rooms(openai::parse_choices(answer, chat, where)); });
    fuzz::run([&] {
      const auto found = answer.find("data");
      const std::size_t count = found != answer.end() && found->is_array() ? std::max<std::size_t>(1, found->size()) : 1;
      const std::vector<std::vector<float>> vectors = openai::parse_embeddings(answer, count, where);
      FUZZ_CHECK(vectors.size() == count);
      for (const std::vector<float>& v : vectors) {
        FUZZ_CHECK(!v.empty());
        double squares = 0;
        for (const float x : v) {
          FUZZ_CHECK(std::isfinite(x));
          squares += double(x) * x;
        }
        FUZZ_CHECK(std::abs(squares - 1) < 1e-3);
      }
    });
    fuzz::run([&] { openai::parse_model_ids(answer, where); });
  });
}
