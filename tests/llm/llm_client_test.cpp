// The HTTP layer and the OpenAI client against a real server on 127.0.0.1 (tests/openai_test_server).
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <optional>
#include <thread>

#include "io/parallel.hpp"
#include "llm/http_client.hpp"
#include "llm/openai_client.hpp"
#include "openai_test_server.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::error_of;
using test::MemoryAnswerCache;
using test::OpenAiTestServer;
using Failure = OpenAiTestServer::Failure;

// Tiny waits, so that the retry tests take milliseconds.
HttpOptions fast_options() {
  return {.connect_timeout_s = 1, .read_timeout_s = 2, .max_retries = 3, .initial_backoff_s = 0.001,
          .max_backoff_s = 0.01, .max_in_flight = 4};
}

SamplingOptions five_samples() {
  return {.n = 5, .temperature = 0.7, .max_tokens = 8, .stop = {"\n", "."}, .seed = 10};
}

const std::vector<std::string> kFiveRooms = {"room 10", "room 11", "room 12", "room 13", "room 14"};
const std::string kPrompt = "I think I see a bed, lamp here. Therefore, this place is most probably a ";

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Sets or clears an environment variable for one test, restoring it after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) setenv(name, value, 1);
    else unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_, old_->c_str(), 1);
    else unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// Neither key is set unless a test sets one.
class LlmClient : public ::testing::Test {
  ScopedEnv fmloc_key_{"FMLOC_LLM_API_KEY", nullptr};
  ScopedEnv openai_key_{"OPENAI_API_KEY", nullptr};
};

TEST_F(LlmClient, CompletionsOfAServerHonouringNTakeOneRequest) {
  OpenAiTestServer server;
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  ASSERT_EQ(server.requests("/v1/completions"), 1);
  const nlohmann::json body = server.bodies("/v1/completions")[0];
  nlohmann::json expected = nlohmann::json::parse(R"({"model": "test-model", "n": 5, "temperature": 0.7,
      "max_tokens": 8, "stop": ["\n", "."], "seed": 10})");
  expected["prompt"] = kPrompt;
  EXPECT_EQ(body, expected);
}

TEST_F(LlmClient, ServerIgnoringNIsAskedForEachSampleWithSeedPlusK) {
  OpenAiTestServer server;
  server.set_honour_n(false);
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  const std::vector<nlohmann::json> bodies = server.bodies("/v1/completions");
  ASSERT_EQ(bodies.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(bodies[k]["seed"], 10 + k);
    EXPECT_EQ(bodies[k]["n"], k == 0 ? 5 : 1);
  }
}

TEST_F(LlmClient, ChoicesAreOrderedByIndex) {
  OpenAiTestServer server;
  server.set_reverse_order(true);
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  EXPECT_EQ(client.chat("test-model", kPrompt, five_samples()), kFiveRooms);
}

TEST_F(LlmClient, ChatSendsThePromptAsTheUserMessage) {
  OpenAiTestServer server;
  server.set_answer([](const std::string& prompt, std::int64_t seed) {
    return prompt == kPrompt ? "Bedroom " + std::to_string(seed) : "wrong prompt";
  });
  OpenAiClient client(server.url(), fast_options());
  SamplingOptions sampling = five_samples();
  sampling.n = 2;
  EXPECT_EQ(client.chat("test-model", kPrompt, sampling), (std::vector<std::string>{"Bedroom 10", "Bedroom 11"}));
  ASSERT_EQ(server.requests("/v1/chat/completions"), 1);
  EXPECT_EQ(server.requests("/v1/completions"), 0);
  EXPECT_EQ(server.bodies("/v1/chat/completions")[0]["messages"],
            nlohmann::json::parse(R"([{"role": "user", "content": ")" + kPrompt + R"("}])"));
}

TEST_F(LlmClient, RetriesAfter429WaitingRetryAfterUpToTheCap) {
  OpenAiTestServer server;
  server.fail_next(2, Failure::TooManyRequests);
  HttpOptions options = fast_options();
  options.max_backoff_s = 0.05;  // Retry-After: 1 capped; the backoff alone would wait 1 ms, then 2
  OpenAiClient client(server.url(), options);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  const double elapsed = seconds_since(start);
  EXPECT_EQ(server.requests("/v1/completions"), 3);
  EXPECT_GE(elapsed, 0.095);
  EXPECT_LT(elapsed, 0.9);
}

TEST_F(LlmClient, RetriesAfter500) {
  OpenAiTestServer server;
  server.fail_next(2, Failure::ServerError);
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  EXPECT_EQ(server.requests("/v1/completions"), 3);
}

TEST_F(LlmClient, GivesUpOnAServerFailingAfterTheRetries) {
  OpenAiTestServer server;
  server.fail_next(100, Failure::ServerError);
  OpenAiClient client(server.url(), fast_options());
  const std::string error = error_of([&] { client.completions("test-model", kPrompt, five_samples()); });
  EXPECT_EQ(error, server.url() +
                       "/v1/completions: 500 Internal Server Error: the model crashed (gave up after 4 tries)");
  EXPECT_EQ(server.requests("/v1/completions"), 4);
}

TEST_F(LlmClient, UnauthorizedNamesTheServerAndNeverTheKey) {
  const std::string key = "sk-fmloc-test-secret-4711";
  ScopedEnv env("FMLOC_LLM_API_KEY", key.c_str());
  OpenAiTestServer server;
  server.fail_next(1, Failure::Unauthorized);  // its message echoes the key
  OpenAiClient client(server.url(), fast_options());
  const std::string error = error_of([&] { client.completions("test-model", kPrompt, five_samples()); });
  EXPECT_EQ(error, server.url() + ": 401 Unauthorized: check FMLOC_LLM_API_KEY: Incorrect API key provided: ***");
  EXPECT_EQ(error.find(key), std::string::npos);
  EXPECT_EQ(server.authorizations(), std::vector<std::string>{"Bearer " + key});  // not retried
}

TEST_F(LlmClient, ApiKeyFromOpenAiApiKeyWhenFmlocsIsUnset) {
  OpenAiTestServer server;
  {
    ScopedEnv env("OPENAI_API_KEY", "sk-openai");
    OpenAiClient(server.url(), fast_options()).models();
    ScopedEnv fmloc_env("FMLOC_LLM_API_KEY", "sk-fmloc");
    OpenAiClient(server.url(), fast_options()).models();
  }
  OpenAiClient(server.url(), fast_options()).models();
  EXPECT_EQ(server.authorizations(), (std::vector<std::string>{"Bearer sk-openai", "Bearer sk-fmloc", ""}));
}

TEST_F(LlmClient, UnauthorizedWithoutKeySaysNoneIsSet) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::Unauthorized);
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(error_of([&] { client.models(); }),
            server.url() + ": 401 Unauthorized: check FMLOC_LLM_API_KEY (neither it nor OPENAI_API_KEY is set): "
                           "Incorrect API key provided: ");
}

TEST_F(LlmClient, UnknownModelNamesTheModelAndTheServer) {
  OpenAiTestServer server;
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(error_of([&] { client.completions("llama-9000", kPrompt, five_samples()); }),
            "model 'llama-9000' not found on " + server.url() +
                ": The model `llama-9000` does not exist or you do not have access to it.");
  EXPECT_EQ(server.total_requests(), 1);
}

TEST_F(LlmClient, MissingEndpointNamesTheEndpointAndTheModel) {
  OpenAiTestServer server;
  server.disable("/v1/chat/completions");
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(error_of([&] { client.chat("test-model", kPrompt, five_samples()); }),
            server.url() +
                "/v1/chat/completions: 404 Not Found: the server has no such endpoint or no model 'test-model'");
}

TEST_F(LlmClient, MalformedJsonNamesTheServerAndEndpoint) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::MalformedJson);
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(error_of([&] { client.completions("test-model", kPrompt, five_samples()); }),
            server.url() + "/v1/completions answered with malformed JSON: not JSON");
  EXPECT_EQ(server.requests("/v1/completions"), 1);
}

TEST_F(LlmClient, DroppedConnectionIsRetried) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::DropConnection);
  OpenAiClient client(server.url(), fast_options());
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  EXPECT_EQ(server.requests("/v1/completions"), 2);

  server.fail_next(100, Failure::DropConnection);
  EXPECT_EQ(error_of([&] { client.completions("test-model", "another prompt", five_samples()); }),
            server.url() + "/v1/completions: the connection was lost while reading the answer (gave up after 4 tries)");
}

long max_rss_kb() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

// A gzip bomb: a small answer that inflates to 256 MiB stops at the 64 MiB cap, memory bounded.
TEST_F(LlmClient, AnAnswerPastTheCapFailsWithMemoryBounded) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::GzipBomb);
  HttpOptions options = fast_options();
  options.read_timeout_s = 30;  // the server deflates 256 MiB before it answers; a busy machine is slow at it
  OpenAiClient client(server.url(), options);
  const long before = max_rss_kb();
  EXPECT_EQ(error_of([&] { client.completions("test-model", kPrompt, five_samples()); }),
            server.url() + "/v1/completions: the answer is larger than 67108864 bytes");
#ifndef __SANITIZE_ADDRESS__  // AddressSanitizer's quarantine keeps freed buffers resident
  EXPECT_LT(max_rss_kb() - before, 2 * 64 * 1024);  // below twice the cap, far from 256 MiB
#endif
  EXPECT_EQ(server.requests("/v1/completions"), 1);  // not retried: it would be as large again
}

// A server that sends a byte now and then passes every read timeout; the request's deadline ends it.
TEST_F(LlmClient, AServerTricklingBytesMeetsTheDeadline) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::Trickle);
  HttpOptions options = fast_options();
  options.deadline_s = 0.5;
  OpenAiClient client(server.url(), options);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(error_of([&] { client.completions("test-model", kPrompt, five_samples()); }),
            server.url() + "/v1/completions: no complete answer within 0.5 s (the request deadline)");
  EXPECT_LT(seconds_since(start), 2.0);
  EXPECT_EQ(server.requests("/v1/completions"), 1);
}

// A server's message reaches the terminal with its control characters escaped.
TEST_F(LlmClient, EscapeSequencesOfAServerArePrintedEscaped) {
  OpenAiTestServer server;
  server.fail_next(10, Failure::EscapeSequences);
  HttpOptions options = fast_options();
  options.max_retries = 0;
  OpenAiClient client(server.url(), options);
  const std::string message = error_of([&] { client.completions("test-model", kPrompt, five_samples()); });
  EXPECT_EQ(message.find('\x1b'), std::string::npos) << message;
  EXPECT_EQ(message.find('\x07'), std::string::npos) << message;
  EXPECT_NE(message.find("\\x1b]0;pwned\\x07\\x1b[2J\\x1b[31mred"), std::string::npos) << message;
}

TEST_F(LlmClient, ReadTimeoutFailsWithoutRetrying) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::Hang);
  HttpOptions options = fast_options();
  options.read_timeout_s = 0.3;
  OpenAiClient client(server.url(), options);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(error_of([&] { client.completions("test-model", kPrompt, five_samples()); }),
            server.url() + "/v1/completions: no answer within 0.3 s (the read timeout)");
  EXPECT_LT(seconds_since(start), 1.0);
  EXPECT_EQ(server.requests("/v1/completions"), 1);
}

TEST_F(LlmClient, NoServerIsRetriedThenReported) {
  std::string url;
  {
    OpenAiTestServer gone;
    url = gone.url();
  }
  OpenAiClient client(url, fast_options());
  EXPECT_EQ(error_of([&] { client.models(); }), "cannot connect to " + url + " (gave up after 4 tries)");
}

TEST_F(LlmClient, CachedAnswersSendNoRequestTheSecondTime) {
  OpenAiTestServer server;
  server.set_honour_n(false);
  MemoryAnswerCache cache;
  {
    ScopedEnv env("FMLOC_LLM_API_KEY", "sk-first-run");
    OpenAiClient client(server.url(), fast_options(), &cache);
    EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  }
  EXPECT_EQ(server.requests("/v1/completions"), 5);
  ASSERT_EQ(cache.entries().size(), 5u);
  // The key is the request as sent, canonical (keys sorted), with no API key in it.
  const std::vector<nlohmann::json> bodies = server.bodies("/v1/completions");
  for (const nlohmann::json& body : bodies)
    EXPECT_TRUE(cache.entries().contains(answer_cache_key(server.url(), "/v1/completions", body.dump())));

  OpenAiClient client(server.url() + "/v1", fast_options(), &cache);  // another key, the same URL
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  EXPECT_EQ(server.requests("/v1/completions"), 5);

  SamplingOptions other = five_samples();
  other.temperature = 1.0;
  client.completions("test-model", kPrompt, other);
  EXPECT_EQ(server.requests("/v1/completions"), 10);
}

TEST_F(LlmClient, DamagedCachedAnswerIsAskedForAgain) {
  OpenAiTestServer server;
  MemoryAnswerCache cache;
  OpenAiClient client(server.url(), fast_options(), &cache);
  client.completions("test-model", kPrompt, five_samples());
  const std::string key = cache.entries().begin()->first;
  cache.put(key, R"({"choices": "damaged"})");
  EXPECT_EQ(client.completions("test-model", kPrompt, five_samples()), kFiveRooms);
  EXPECT_EQ(server.requests("/v1/completions"), 2);
  EXPECT_NE(cache.entries().at(key), R"({"choices": "damaged"})");
}

TEST_F(LlmClient, FailedAnswersAreNotCached) {
  OpenAiTestServer server;
  server.fail_next(1, Failure::MalformedJson);
  MemoryAnswerCache cache;
  OpenAiClient client(server.url(), fast_options(), &cache);
  EXPECT_NE(error_of([&] { client.completions("test-model", kPrompt, five_samples()); }), "(no error)");
  EXPECT_TRUE(cache.entries().empty());
}

TEST_F(LlmClient, EmbeddingsAreUnitVectorsInTextOrder) {
  OpenAiTestServer server;
  server.set_reverse_order(true);
  MemoryAnswerCache cache;
  OpenAiClient client(server.url(), fast_options(), &cache);
  std::vector<std::string> texts;
  for (int i = 0; i < 150; ++i) texts.push_back("a photo of room " + std::to_string(i * 7));
  const std::vector<std::vector<float>> vectors = client.embeddings("test-model", texts);
  EXPECT_EQ(server.requests("/v1/embeddings"), 3);  // batches of 64
  ASSERT_EQ(vectors.size(), texts.size());
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const std::vector<float> raw = OpenAiTestServer::embedding_of(texts[i]);
    double norm = 0, raw_norm = 0;
    for (float v : vectors[i]) norm += v * v;
    for (float v : raw) raw_norm += v * v;
    EXPECT_NEAR(norm, 1.0, 1e-5);
    ASSERT_EQ(vectors[i].size(), raw.size());
    for (std::size_t d = 0; d < raw.size(); ++d) EXPECT_NEAR(vectors[i][d], raw[d] / std::sqrt(raw_norm), 1e-6);
  }
  EXPECT_EQ(client.embeddings("test-model", texts), vectors);
  EXPECT_EQ(server.requests("/v1/embeddings"), 3);
  EXPECT_TRUE(client.embeddings("test-model", {}).empty());
}

TEST_F(LlmClient, EmbeddingOfNoDirectionIsAnError) {
  OpenAiTestServer server;
  OpenAiClient client(server.url(), fast_options());
  const std::vector<std::string> texts = {"kitchen", ""};  // the stand-in embeds "" as zeros
  EXPECT_EQ(error_of([&] { client.embeddings("test-model", texts); }),
            server.url() + "/v1/embeddings: the embedding of input 1 has no direction (zero or not finite)");
}

TEST_F(LlmClient, ListsModels) {
  OpenAiTestServer server("qwen2.5:0.5b");
  EXPECT_EQ(OpenAiClient(server.url(), fast_options()).models(), std::vector<std::string>{"qwen2.5:0.5b"});
}

TEST_F(LlmClient, BaseUrlDropsV1AndTrailingSlash) {
  OpenAiTestServer server;
  for (const std::string suffix : {"", "/", "/v1", "/v1/"}) {
    OpenAiClient client(server.url() + suffix, fast_options());
    EXPECT_EQ(client.base_url(), server.url());
    client.models();
  }
  EXPECT_EQ(server.requests("/v1/models"), 4);
  EXPECT_EQ(HttpClient("https://api.openai.com/v1", fast_options()).base_url(), "https://api.openai.com");
  EXPECT_EQ(HttpClient("http://proxy:8000/openai/v1", fast_options()).base_url(), "http://proxy:8000/openai");
  EXPECT_EQ(error_of([] { HttpClient("ftp://host:21", fast_options()); }),
            "server URL \"ftp://host:21\": expected http://host:port or https://host[:port]");
  EXPECT_EQ(error_of([] { HttpClient("127.0.0.1:8080", fast_options()); }),
            "server URL \"127.0.0.1:8080\": expected http://host:port or https://host[:port]");
  for (const char* bad : {"http://", "http://host:port", "http://host:70000", "http://[::1", "http://user@host:1",
                          "http://host:8080/v1?key=1"})
    EXPECT_EQ(error_of([&] { HttpClient(bad, fast_options()); }),
              "server URL \"" + std::string(bad) + "\": expected http://host:port or https://host[:port]");
  EXPECT_EQ(HttpClient("http://[::1]:8080/v1", fast_options()).base_url(), "http://[::1]:8080");
  HttpOptions none_in_flight = fast_options();
  none_in_flight.max_in_flight = 0;
  EXPECT_EQ(error_of([&] { HttpClient("http://127.0.0.1:1", none_in_flight); }),
            "server http://127.0.0.1:1: requests in flight 0 is out of range");
}

TEST_F(LlmClient, KeepsAtMostMaxInFlightRequestsOpen) {
  OpenAiTestServer server;
  server.set_delay(std::chrono::milliseconds(20));
  HttpOptions options = fast_options();
  options.max_in_flight = 3;
  OpenAiClient client(server.url(), options);
  std::vector<std::vector<std::string>> answers(12);
  parallel_for(12, [&](int i) {
    answers[i] = client.completions("test-model", "prompt " + std::to_string(i), five_samples());
  }, 8);
  EXPECT_EQ(server.requests("/v1/completions"), 12);
  EXPECT_EQ(server.max_concurrent(), 3);
  for (const auto& a : answers) EXPECT_EQ(a, kFiveRooms);
}

// One client, several threads of the caller's own (what ThreadSanitizer checks: scripts/tsan.sh).
TEST_F(LlmClient, OneClientServesSeveralThreads) {
  OpenAiTestServer server;
  HttpOptions options = fast_options();
  options.max_in_flight = 2;
  OpenAiClient client(server.url(), options);
  std::vector<std::vector<std::string>> answers(6);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < answers.size(); ++i)
    threads.emplace_back([&, i] { answers[i] = client.completions("test-model", "prompt " + std::to_string(i), five_samples()); });
  for (std::thread& t : threads) t.join();
  for (const auto& a : answers) EXPECT_EQ(a, kFiveRooms);
  EXPECT_EQ(server.requests("/v1/completions"), 6);
  EXPECT_LE(server.max_concurrent(), 2);
}

TEST_F(LlmClient, ParallelForRethrowsTheFirstFailure) {
  std::vector<int> done(20, 0);
  EXPECT_EQ(error_of([&] {
              parallel_for(20, [&](int i) {
                if (i == 2 || i == 5) throw Error("task " + std::to_string(i));
                // Longer than a throw takes to be recorded, so that the threads cannot finish the
                // remaining tasks before the failure is seen (they did, now and then, under load).
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
                done[i] = 1;
              }, 3);
            }),
            "task 2");
  EXPECT_EQ(done[0] + done[1], 2);
  // No task starts after one failed: at most the ones already running finish.
  EXPECT_LE(std::accumulate(done.begin(), done.end(), 0), 2 + 3);
}

}  // namespace
}  // namespace fmloc
