// Room answers and the language-model room proposer, the latter against a real server on 127.0.0.1.
#include <gtest/gtest.h>

#include <chrono>

#include "descriptor/room_proposer.hpp"
#include "fmloc/core.hpp"
#include "llm/llm_room_proposer.hpp"
#include "llm/object_answers.hpp"
#include "llm/room_answers.hpp"
#include "openai_test_server.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::error_of;
using test::MemoryAnswerCache;
using test::OpenAiTestServer;

TEST(ObjectAnswers, ParsesTheListsLanguageModelsWrite) {
  using List = std::vector<std::string>;
  EXPECT_EQ(parse_object_list("Refrigerator, a dish rack; the Espresso Machine."),
            (List{"refrigerator", "dish rack", "espresso machine"}));
  EXPECT_EQ(parse_object_list("Here are three objects:\n1. Oven\n2) Sink\n- and a range hood\n\nI hope that helps, really."),
            (List{"oven", "sink", "range hood"}));
  EXPECT_EQ(parse_object_list("* whiteboard\n\xE2\x80\xA2 podium, or lectern"), (List{"whiteboard", "podium", "lectern"}));
  EXPECT_TRUE(parse_object_list("").empty());
  EXPECT_TRUE(parse_object_list("\n\n:,;").empty());
}

TEST(ObjectAnswers, PluralsNameTheSameObject) {
  EXPECT_TRUE(same_object("chair", "chairs"));
  EXPECT_TRUE(same_object("boxes", "box"));
  EXPECT_TRUE(same_object("sink", "sink"));
  EXPECT_FALSE(same_object("chair", "chairman"));
  EXPECT_FALSE(same_object("oven", "stove"));
}

TEST(ObjectAnswers, RanksObjectsByHowManyAnswersNameThem) {
  const std::vector<std::string> answers{"sink, oven, sinks", "oven, kettle", "toaster, oven"};
  // oven in 3 answers; sink (once per answer, its plural too) and kettle and toaster in 1, first seen first.
  EXPECT_EQ(ranked_objects(answers), (std::vector<std::string>{"oven", "sink", "kettle", "toaster"}));
}

TEST(RoomAnswers, ParsesTheRoomOfAnAnswer) {
  EXPECT_EQ(parse_room_answer("Kitchen."), "kitchen");
  EXPECT_EQ(parse_room_answer(" the conference room\nbecause there is a projector"), "conference room");
  EXPECT_EQ(parse_room_answer("an office, probably"), "office");
  EXPECT_EQ(parse_room_answer("\"Living   Room\"!"), "living room");
  EXPECT_EQ(parse_room_answer("  bathroom (with a shower)"), "bathroom");
  EXPECT_EQ(parse_room_answer("children's room"), "children's room");
  EXPECT_EQ(parse_room_answer("A   Salle de Séjour"), "salle de séjour");
  EXPECT_EQ(parse_room_answer("...kitchen"), "kitchen");
}

TEST(RoomAnswers, DropsEmptyAndAbsurdAnswers) {
  EXPECT_EQ(parse_room_answer(""), std::nullopt);
  EXPECT_EQ(parse_room_answer("  \n kitchen"), "kitchen");  // a leading line break does not end the answer
  EXPECT_EQ(parse_room_answer("\n"), std::nullopt);
  EXPECT_EQ(parse_room_answer(". Kitchen"), "kitchen");
  EXPECT_EQ(parse_room_answer("The."), std::nullopt);
  EXPECT_EQ(parse_room_answer("a very long rambling answer with many words in it"), std::nullopt);
  EXPECT_EQ(parse_room_answer("supercalifragilisticexpialidocious-room-of-rooms"), std::nullopt);  // 48 characters
  EXPECT_EQ(parse_room_answer("one two three four"), "one two three four");
  EXPECT_EQ(parse_room_answer("one two three four five"), std::nullopt);
}

TEST(RoomAnswers, CandidatesAreDistinctInFirstSeenOrder) {
  const std::vector<std::string> answers = {"Kitchen.", "", "an office", "the kitchen", "Office, or a kitchen",
                                            "a very long rambling answer with many words in it", "Hallway"};
  EXPECT_EQ(room_candidates(answers), (std::vector<std::string>{"kitchen", "office", "hallway"}));
}

// Neither API key is set, so no test depends on the environment it runs in.
class LlmRoomProposerSuite : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv("FMLOC_LLM_API_KEY");
    unsetenv("OPENAI_API_KEY");
  }

  LlmRoomProposerOptions options(const OpenAiTestServer& server) const {
    LlmRoomProposerOptions o{.base_url = server.url() + "/v1", .model = "test-model"};
    o.http = {.connect_timeout_s = 1, .read_timeout_s = 2, .max_retries = 2, .initial_backoff_s = 0.001,
              .max_backoff_s = 0.01, .max_in_flight = 4};
    return o;
  }

  static RoomRequest request(const std::string& prompt) {
    return {.objects = {}, .object_labels = {}, .prompt = prompt};
  }
};

// Answers for the oven prompt name kitchens in several spellings; the desk prompt rambles once.
std::string scripted_answer(const std::string& prompt, std::int64_t seed) {
  if (prompt.find("oven") != std::string::npos) {
    const char* answers[] = {"Kitchen.", " the kitchen\nbecause of the oven", "kitchenette", "a dining room, maybe",
                             "kitchen"};
    return answers[seed % 5];
  }
  if (prompt.find("desk") != std::string::npos)
    return seed % 5 == 0 ? "a very long rambling answer with many words in it" : "an office";
  return "";
}

TEST_F(LlmRoomProposerSuite, ProposesTheDistinctRoomsOfEachPromptsAnswers) {
  OpenAiTestServer server;
  server.set_answer(scripted_answer);
  LlmRoomProposer proposer(options(server));
  const std::vector<RoomRequest> requests = {request("I think I see a oven here."),
                                             request("I think I see a desk here.")};
  const std::vector<std::vector<std::string>> rooms = proposer.propose(requests);
  EXPECT_EQ(rooms, (std::vector<std::vector<std::string>>{{"kitchen", "kitchenette", "dining room"}, {"office"}}));
  EXPECT_EQ(server.requests("/v1/completions"), 2);
  for (const nlohmann::json& body : server.bodies("/v1/completions")) {
    EXPECT_EQ(body["n"], 5);
    EXPECT_EQ(body["max_tokens"], 8);
    EXPECT_EQ(body["stop"], nlohmann::json::array({"\n", "."}));
  }
}

TEST_F(LlmRoomProposerSuite, ChatApiAndAServerIgnoringN) {
  OpenAiTestServer server;
  server.set_answer(scripted_answer);
  server.set_honour_n(false);
  LlmRoomProposerOptions o = options(server);
  o.api = parse_llm_api("chat");
  o.samples = 3;
  LlmRoomProposer proposer(o);
  const std::vector<RoomRequest> requests = {request("I think I see a oven here.")};
  EXPECT_EQ(proposer.propose(requests), (std::vector<std::vector<std::string>>{{"kitchen", "kitchenette"}}));
  EXPECT_EQ(server.requests("/v1/chat/completions"), 3);
}

TEST_F(LlmRoomProposerSuite, FallsBackWithAWarningWhenNoAnswerNamesARoom) {
  OpenAiTestServer server;
  server.set_answer([](const std::string& prompt, std::int64_t) {
    return prompt.find("oven") != std::string::npos ? "kitchen" : "a very long rambling answer with many words in it";
  });
  // The vocabulary's "hallway" matches the one object best.
  Matrix rooms(2, 2);
  rooms.data = {1, 0, 0, 1};
  Matrix labels(1, 2);
  labels.data = {0, 1};
  VocabularyRoomProposer vocabulary({"office", "hallway"}, rooms, labels, 1, "test vocabulary");
  LlmRoomProposer proposer(options(server), nullptr, &vocabulary);
  const std::vector<RoomRequest> requests = {
      {.objects = {{0, 1.0f}}, .object_labels = {"door"}, .prompt = "I think I see a door here."},
      request("I think I see a oven here.")};
  // The warning goes to the log callback; the library prints nothing itself.
  std::vector<std::string> warnings;
  set_log_callback([&](LogLevel level, std::string_view message) {
    EXPECT_EQ(level, LogLevel::Warning);
    warnings.emplace_back(message);
  });
  testing::internal::CaptureStderr();
  const std::vector<std::vector<std::string>> got = proposer.propose(requests);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  set_log_callback({});
  EXPECT_EQ(got, (std::vector<std::vector<std::string>>{{"hallway"}, {"kitchen"}}));
  EXPECT_EQ(warnings, std::vector<std::string>{"test-model at " + server.url() +
                                               " named no room in its answers to \"I think I see a door here.\"; "
                                               "asking the fallback proposer"});
}

TEST_F(LlmRoomProposerSuite, WithoutFallbackAPromptWithoutRoomsGetsNone) {
  OpenAiTestServer server;
  server.set_answer([](const std::string&, std::int64_t) { return ""; });
  LlmRoomProposer proposer(options(server));
  const std::vector<RoomRequest> requests = {request("I think I see a lamp here.")};
  std::string warning;
  set_log_callback([&](LogLevel, std::string_view message) { warning = message; });
  EXPECT_EQ(proposer.propose(requests), std::vector<std::vector<std::string>>{{}});
  set_log_callback({});
  EXPECT_NE(warning.find("\"I think I see a lamp here.\"; no room candidates"), std::string::npos) << warning;
}

TEST_F(LlmRoomProposerSuite, KeepsAtMostMaxInFlightRequestsOpen) {
  OpenAiTestServer server;
  server.set_answer([](const std::string&, std::int64_t) { return "office"; });
  server.set_delay(std::chrono::milliseconds(20));
  LlmRoomProposerOptions o = options(server);
  o.http.max_in_flight = 2;
  LlmRoomProposer proposer(o);
  std::vector<RoomRequest> requests;
  for (int i = 0; i < 8; ++i) requests.push_back(request("prompt " + std::to_string(i)));
  const std::vector<std::vector<std::string>> rooms = proposer.propose(requests);
  EXPECT_EQ(rooms, std::vector<std::vector<std::string>>(8, {"office"}));
  EXPECT_EQ(server.requests("/v1/completions"), 8);
  EXPECT_EQ(server.max_concurrent(), 2);
}

TEST_F(LlmRoomProposerSuite, CachedAnswersMakeTheSecondRunSilent) {
  OpenAiTestServer server;
  server.set_answer(scripted_answer);
  MemoryAnswerCache cache;
  const std::vector<RoomRequest> requests = {request("I think I see a oven here."),
                                             request("I think I see a desk here.")};
  const auto first = LlmRoomProposer(options(server), &cache).propose(requests);
  EXPECT_EQ(LlmRoomProposer(options(server), &cache).propose(requests), first);
  EXPECT_EQ(server.requests("/v1/completions"), 2);
}

TEST_F(LlmRoomProposerSuite, ServerErrorsReachTheCaller) {
  OpenAiTestServer server;
  LlmRoomProposerOptions o = options(server);
  o.model = "missing-model";
  LlmRoomProposer proposer(o);
  const std::vector<RoomRequest> requests = {request("I think I see a oven here.")};
  EXPECT_EQ(error_of([&] { proposer.propose(requests); }),
            "model 'missing-model' not found on " + server.url() +
                ": The model `missing-model` does not exist or you do not have access to it.");
}

TEST_F(LlmRoomProposerSuite, IdentityNamesServerModelAndSamplingButNoKey) {
  setenv("FMLOC_LLM_API_KEY", "sk-never-in-identity", 1);
  OpenAiTestServer server;
  LlmRoomProposer proposer(options(server));
  unsetenv("FMLOC_LLM_API_KEY");
  EXPECT_EQ(proposer.identity(), "openai-compatible completions " + server.url() +
                                     " model test-model samples 5 temperature 0.7 max_tokens 8 seed 0 stop "
                                     "[\"\\n\",\".\"]");
}

TEST_F(LlmRoomProposerSuite, RejectsOptionsOutOfRange) {
  OpenAiTestServer server;
  LlmRoomProposerOptions o = options(server);
  o.samples = 0;
  EXPECT_EQ(error_of([&] { LlmRoomProposer p(o); }),
            "language model at " + server.url() + "/v1: samples must be at least 1, not 0");
  o = options(server);
  o.model = "";
  EXPECT_EQ(error_of([&] { LlmRoomProposer p(o); }), "language model at " + server.url() + "/v1: no model named");
  EXPECT_EQ(error_of([] { parse_llm_api("responses"); }),
            "language-model API \"responses\": expected \"completions\" or \"chat\"");
  EXPECT_EQ(llm_api_name(LlmApi::Chat), "chat");
}

}  // namespace
}  // namespace fmloc
