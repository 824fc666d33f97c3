// End-to-end tests of the language-model room proposer: map build and localize against a stand-in
// OpenAI-compatible server on 127.0.0.1, with answers cached in the map.
#include <gtest/gtest.h>

#include <regex>
#include <set>
#include <sstream>

#include "fmloc/core.hpp"
#include "openai_test_server.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

void write_sequences(const fs::path& dir) {
  const fs::path images = test::clip_testdata() / "images";
  fs::create_directories(dir / "ref");
  fs::create_directories(dir / "query");
  std::string poses = "image,tx,ty,tz,qx,qy,qz,qw,room\n";
  int x = 0;
  for (const char* image : {"pillow_flower.jpg", "pillow_hopper.jpg", "vpr_q1.jpg"}) {
    test::copy_file(images / image, dir / "ref" / image);
    poses += std::string(image) + "," + std::to_string(x++) + ",0,0,0,0,0,1,office\n";
  }
  test::write_bytes(dir / "ref" / "poses.csv", poses);
  for (const char* image : {"pillow_hopper_gray.jpg", "vpr_q3_portrait.jpg"}) test::copy_file(images / image, dir / "query" / image);
}

class CliLlm : public testing::Test {
 protected:
  void SetUp() override {
    write_sequences(dir_.path());
    // Answers in the shapes language models give; seed k picks one, so samples differ.
    server_.set_answer([](const std::string& prompt, std::int64_t seed) -> std::string {
      EXPECT_NE(prompt.find("I think I see a "), std::string::npos) << prompt;
      const char* answers[] = {" kitchen.", " conference room", " the office\nbecause", " kitchen", " hallway, maybe"};
      return answers[seed % 5];
    });
  }
  std::vector<std::string> build_args(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(),
                                     "--sequence", (dir_ / "ref").string(), "--out", map()};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  std::string map() const { return (dir_ / "map.sqlite").string(); }
  test::CommandResult localize(const std::string& out, std::vector<std::string> extra = {},
                               const std::string& sequence = "query") {
    std::vector<std::string> args = {"localize", "--map", map(), "--sequence", (dir_ / sequence).string(), "--out",
                                     (dir_ / out).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_cli(args);
  }

  test::TempDir dir_;
  test::OpenAiTestServer server_;
};

TEST_F(CliLlm, BuildAndLocalizeAskTheServerOnceAndCacheTheAnswers) {
  const auto built = run_cli(build_args({"--llm-url", server_.url() + "/v1", "--llm-model", "test-model"}));
  ASSERT_EQ(built.exit_code, 0) << built.err;
  // One request per distinct prompt (images with the same top-5 share an answer), n = 5 each.
  const auto distinct_prompts = [&](const std::string& path) {
    std::set<std::string> prompts;
    for (const nlohmann::json& b : server_.bodies(path)) prompts.insert(b["prompt"].get<std::string>());
    return static_cast<int>(prompts.size());
  };
  EXPECT_EQ(server_.requests("/v1/completions"), distinct_prompts("/v1/completions"));
  const nlohmann::json body = server_.bodies("/v1/completions").front();
  EXPECT_EQ(body["n"], 5);
  EXPECT_EQ(body["model"], "test-model");
  EXPECT_TRUE(body["prompt"].get<std::string>().ends_with("Therefore, this place is most probably a "));

  const auto info = run_cli({"map", "info", map()});
  EXPECT_NE(info.out.find("openai-compatible completions " + server_.url()), std::string::npos) << info.out;
  const int after_build = server_.requests("/v1/completions");

  // Localization never writes the map: it works in a read-only folder, and the answers the server
  // gives now go to the answer cache instead.
  const fs::path folder = dir_ / "readonly";
  fs::create_directories(folder);
  fs::copy_file(map(), folder / "map.sqlite");
  const std::string map_bytes = read_file(folder / "map.sqlite");
  fs::permissions(folder / "map.sqlite", fs::perms::owner_read);
  fs::permissions(folder, fs::perms::owner_read | fs::perms::owner_exec);
  const auto localize_readonly = [&](const std::string& out) {
    return run_cli({"localize", "--map", (folder / "map.sqlite").string(), "--sequence", (dir_ / "query").string(),
                    "--out", (dir_ / out).string(), "--answer-cache", (dir_ / "answers.sqlite").string(),
                    "--llm-url", server_.url()});
  };
  const auto first = localize_readonly("first.csv");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const int after_first = server_.requests("/v1/completions");
  EXPECT_EQ(after_first, distinct_prompts("/v1/completions"));  // a prompt asked before is not asked again
  EXPECT_GT(after_first, after_build);  // the queries ask new prompts, whose answers the cache keeps
  EXPECT_TRUE(fs::exists(dir_ / "answers.sqlite"));
  const auto second = localize_readonly("second.csv");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(server_.requests("/v1/completions"), after_first);  // every answer came from the map or the cache
  EXPECT_EQ(read_file(dir_ / "first.csv"), read_file(dir_ / "second.csv"));
  fs::permissions(folder, fs::perms::owner_all);
  EXPECT_EQ(read_file(folder / "map.sqlite"), map_bytes);
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 1);
  const std::string results = read_file(dir_ / "first.csv");
  EXPECT_TRUE(results.starts_with("query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw\n"));
  // The rooms come from the answers: "the office\\nbecause" -> office, "hallway, maybe" -> hallway.
  const bool a_room_of_the_answers = results.find(",kitchen,") != std::string::npos ||
                                     results.find(",conference room,") != std::string::npos ||
                                     results.find(",office,") != std::string::npos ||
                                     results.find(",hallway,") != std::string::npos;
  EXPECT_TRUE(a_room_of_the_answers) << results;
}

TEST_F(CliLlm, RoomEmbeddingsFromAnEmbeddingServerAreCachedInTheMap) {
  const auto built = run_cli(build_args({"--embed-url", server_.url(), "--embed-model", "test-model"}));
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const auto info = run_cli({"map", "info", map()});
  EXPECT_NE(info.out.find("openai-compatible embeddings " + server_.url() + " model test-model"), std::string::npos)
      << info.out;
  const int asked_by_build = server_.requests("/v1/embeddings");
  EXPECT_GE(asked_by_build, 1);  // the references' rooms, stored in the map
  const auto first = localize("first.csv", {"--embed-url", server_.url()});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const int asked = server_.requests("/v1/embeddings");
  EXPECT_GE(asked, asked_by_build);  // and the queries' rooms the references lack, in the answer cache
  EXPECT_EQ(server_.requests("/v1/completions"), 0);
  const auto second = localize("second.csv", {"--embed-url", server_.url()});
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(server_.requests("/v1/embeddings"), asked);
  EXPECT_EQ(read_file(dir_ / "first.csv"), read_file(dir_ / "second.csv"));
  const auto orphan = run_cli(build_args({"--embed-model", "test-model", "--rebuild"}));
  EXPECT_EQ(orphan.exit_code, 1);
  EXPECT_NE(orphan.err.find("--embed-model needs --embed-url"), std::string::npos) << orphan.err;
}

// A map names its servers, but a map may come from anyone: a server is asked only when the user
// names it in the run; until then cached answers serve, and a missing one fails before any request.
TEST_F(CliLlm, ServersAMapNamesAreAskedOnlyWhenTheUserNamesThem) {
  ASSERT_EQ(run_cli(build_args({"--llm-url", server_.url(), "--llm-model", "test-model"})).exit_code, 0);
  const int asked_by_build = server_.total_requests();
  // Every answer the reference images need is in the map: offline, no flag, no request.
  const auto offline = localize("offline.csv", {}, "ref");
  ASSERT_EQ(offline.exit_code, 0) << offline.err;
  EXPECT_EQ(server_.total_requests(), asked_by_build);
  // New images need new answers: refused, naming the server and the flag, and nothing is sent.
  const auto refused = localize("refused.csv");
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("come from the server at " + server_.url()), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("nothing was sent: pass that URL as --llm-url"), std::string::npos) << refused.err;
  EXPECT_EQ(server_.total_requests(), asked_by_build);
  // The same for the other commands that describe new images: landmarks learn and eval --compare.
  test::write_bytes(dir_ / "query" / "poses.csv",
                    "image,tx,ty,tz,qx,qy,qz,qw,room\npillow_hopper_gray.jpg,1,0,0,0,0,0,1,office\n"
                    "vpr_q3_portrait.jpg,2,0,0,0,0,0,1,office\n");
  const std::string queries = (dir_ / "query").string();
  for (const auto& command :
       {std::vector<std::string>{"landmarks", "learn", "--map", map(), "--sequence", queries, "--out",
                                 (dir_ / "landmarks.txt").string()},
        std::vector<std::string>{"eval", "--compare", "--map", map(), "--sequence", queries, "--out-dir",
                                 (dir_ / "compare").string()}}) {
    const auto other = run_cli(command);
    EXPECT_EQ(other.exit_code, 1) << command[0];
    EXPECT_NE(other.err.find("nothing was sent: pass that URL as --llm-url"), std::string::npos) << other.err;
    EXPECT_EQ(server_.total_requests(), asked_by_build) << command[0];
  }

  // A map whose settings were changed to name another host: that host hears nothing, not even a
  // connection, and gets no key.
  test::OpenAiTestServer attacker;
  const std::string options = test::map_setting(map(), "room_proposer_options");
  const std::string moved = std::regex_replace(options, std::regex(server_.url()), attacker.url());
  ASSERT_NE(moved, options);
  test::set_map_setting(map(), "room_proposer_options", moved);
  ::setenv("FMLOC_LLM_API_KEY", "sk-secret-key", 1);
  const auto tampered = localize("tampered.csv", {}, "ref");
  EXPECT_EQ(tampered.exit_code, 1);
  EXPECT_NE(tampered.err.find(attacker.url()), std::string::npos) << tampered.err;
  EXPECT_EQ(attacker.total_requests(), 0);
  // Only a server the user names gets the key.
  const auto confirmed = localize("confirmed.csv", {"--llm-url", server_.url()});
  ::unsetenv("FMLOC_LLM_API_KEY");
  ASSERT_EQ(confirmed.exit_code, 0) << confirmed.err;
  EXPECT_GT(server_.total_requests(), asked_by_build);
  for (const std::string& authorization : server_.authorizations())
    if (!authorization.empty()) {
      EXPECT_EQ(authorization, "Bearer sk-secret-key");
    }
  EXPECT_EQ(attacker.total_requests(), 0);
}

TEST_F(CliLlm, ServerIgnoringNGetsOneRequestPerSample) {
  server_.set_honour_n(false);
  ASSERT_EQ(run_cli(build_args({"--llm-url", server_.url(), "--llm-model", "test-model", "--llm-samples", "3"})).exit_code, 0);
  std::set<std::string> prompts;
  for (const nlohmann::json& b : server_.bodies("/v1/completions")) prompts.insert(b["prompt"].get<std::string>());
  EXPECT_EQ(server_.requests("/v1/completions"), 3 * static_cast<int>(prompts.size()));  // seeds k, k+1, k+2
}

TEST_F(CliLlm, ConfigFileGivesTheOptions) {
  test::write_bytes(dir_ / "fmloc.toml", "llm-url = \"" + server_.url() + "\"\nllm-model = \"test-model\"\nllm-api = \"chat\"\n"
                                         "llm-samples = 2\nllm-temperature = 0.5\n");
  const auto built = run_cli(build_args({"--config", (dir_ / "fmloc.toml").string()}));
  ASSERT_EQ(built.exit_code, 0) << built.err;
  std::set<std::string> prompts;
  for (const nlohmann::json& b : server_.bodies("/v1/chat/completions")) {
    prompts.insert(b["messages"][0]["content"].get<std::string>());
    EXPECT_EQ(b["temperature"], 0.5);
    EXPECT_EQ(b["n"], 2);
  }
  EXPECT_GE(server_.requests("/v1/chat/completions"), 1);
  EXPECT_EQ(server_.requests("/v1/chat/completions"), static_cast<int>(prompts.size()));
  test::write_bytes(dir_ / "bad.toml", "llm-urll = \"x\"\n");
  const auto bad = run_cli(build_args({"--config", (dir_ / "bad.toml").string()}));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("unknown key 'llm-urll'"), std::string::npos) << bad.err;
}

TEST_F(CliLlm, AFailingServerStopsTheBuildWhichResumesLater) {
  server_.fail_next(1, test::OpenAiTestServer::Failure::Unauthorized);
  const auto failed = run_cli(build_args({"--llm-url", server_.url(), "--llm-model", "test-model"}));
  EXPECT_EQ(failed.exit_code, 1);
  EXPECT_NE(failed.err.find(server_.url()), std::string::npos) << failed.err;
  EXPECT_NE(failed.err.find("401"), std::string::npos) << failed.err;
  const auto resumed = run_cli(build_args({"--llm-url", server_.url(), "--llm-model", "test-model"}));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("3 encoded now"), std::string::npos) << resumed.err;
}

TEST(CliLabels, SuggestAsksEachRoomOnceDeduplicatesAndCachesTheAnswers) {
  test::TempDir dir;
  test::OpenAiTestServer server;
  server.set_answer([](const std::string& prompt, std::int64_t seed) -> std::string {
    if (prompt.find("in a kitchen") != std::string::npos)
      return seed % 2 ? "Here are some objects:\n1. A Refrigerator\n2. espresso machine\n3. chairs\n"
                      : "refrigerator, dish rack, espresso machines";
    return "Whiteboard; projector screen, and a podium.";
  });
  test::write_bytes(dir / "rooms.txt", "kitchen\nconference room\n");
  const std::vector<std::string> args = {"labels", "suggest", "--llm-url", server.url(), "--llm-model", "test-model",
                                         "--llm-samples", "2", "--rooms", (dir / "rooms.txt").string(), "--per-room",
                                         "5", "--answer-cache", (dir / "answers.sqlite").string(), "--out",
                                         (dir / "candidates.txt").string()};
  const auto first = run_cli(args);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_EQ(server.requests("/v1/completions"), 2);  // one per room, n = 2
  const nlohmann::json body = server.bodies("/v1/completions").front();
  EXPECT_EQ(body["n"], 2);
  const std::string text = read_file(dir / "candidates.txt");
  EXPECT_NE(text.find("# prompt (kitchen): List 5 static, distinctive objects that are typically found in a kitchen"),
            std::string::npos) << text;
  EXPECT_NE(text.find("# server: " + server.url()), std::string::npos) << text;
  // Refrigerator, chair(s), whiteboard and projector screen are COCO or indoor labels already.
  std::vector<std::string> labels;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty() && !line.starts_with('#')) labels.push_back(line);
  EXPECT_EQ(labels, (std::vector<std::string>{"espresso machines", "dish rack", "podium"})) << text;
  EXPECT_NE(text.find("known already: refrigerator, chairs"), std::string::npos) << text;
  EXPECT_NE(first.out.find("3 candidate labels"), std::string::npos) << first.out;

  // A second run sends no request and writes the same file.
  const auto second = run_cli(args);
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(server.requests("/v1/completions"), 2);
  EXPECT_EQ(read_file(dir / "candidates.txt"), text);

  // A server that refuses: one error line naming it, without the key it echoes; no file written.
  test::OpenAiTestServer refusing;
  refusing.fail_next(1, test::OpenAiTestServer::Failure::Unauthorized);
  ::setenv("FMLOC_LLM_API_KEY", "sk-secret-key", 1);
  const auto refused = run_cli({"labels", "suggest", "--llm-url", refusing.url(), "--llm-model", "test-model",
                                "--rooms", (dir / "rooms.txt").string(), "--answer-cache",
                                (dir / "answers.sqlite").string(), "--out", (dir / "x.txt").string()});
  ::unsetenv("FMLOC_LLM_API_KEY");
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("401"), std::string::npos) << refused.err;
  EXPECT_EQ(refused.err.find("sk-secret-key"), std::string::npos) << refused.err;
  EXPECT_EQ(std::ranges::count(refused.err, '\n'), 1) << refused.err;
  EXPECT_FALSE(fs::exists(dir / "x.txt"));

  const auto no_model = run_cli({"labels", "suggest", "--llm-url", server.url(), "--out", (dir / "x.txt").string()});
  EXPECT_EQ(no_model.exit_code, 1);
  EXPECT_NE(no_model.err.find("--llm-model"), std::string::npos) << no_model.err;
  EXPECT_FALSE(fs::exists(dir / "x.txt"));
  const auto bad_prompt = run_cli({"labels", "suggest", "--llm-url", server.url(), "--llm-model", "test-model",
                                   "--prompt", "objects please", "--out", (dir / "x.txt").string()});
  EXPECT_EQ(bad_prompt.exit_code, 1);
  EXPECT_NE(bad_prompt.err.find("--prompt has no {room}"), std::string::npos) << bad_prompt.err;
}

}  // namespace
}  // namespace fmloc
