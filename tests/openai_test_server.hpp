#pragma once
// A stand-in for an OpenAI-compatible server (llama-server, Ollama, vLLM, OpenAI) on 127.0.0.1,
// for testing the language-model and embedding clients over a real socket: /v1/completions,
// /v1/chat/completions, /v1/embeddings and /v1/models answer with the JSON shapes those servers use,
// and the next requests can be made to fail in the ways real servers do.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "llm/openai_client.hpp"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace fmloc::test {

class OpenAiTestServer {
 public:
  enum class Failure {
    TooManyRequests,  // 429 with Retry-After: 1
    ServerError,      // 500 with an error body
    Unauthorized,     // 401 whose message echoes the key sent, as some servers do
    MalformedJson,    // 200 with a cut-off JSON body
    DropConnection,   // 200 that promises more body than it sends, then closes the connection
    Hang,             // no answer until the server stops (5 s at most)
    GzipBomb,         // 200, Content-Encoding: gzip, a body of 1 MB that inflates to 256 MiB
    Trickle,          // 200 whose body comes one byte every 100 ms, until the server stops
    EscapeSequences,  // 500 whose message holds a terminal's escape sequences
  };
  // The text of one choice. sample_seed is the request's seed plus the choice's index, so a server
  // that honours n and one that asks for each sample with seed + k give the same answers.
  using AnswerFunction = std::function<std::string(const std::string& prompt, std::int64_t sample_seed)>;

  // Serves one model; requests naming another get OpenAI's 404 "model not found".
  explicit OpenAiTestServer(std::string model = "test-model");
  ~OpenAiTestServer();
  OpenAiTestServer(const OpenAiTestServer&) = delete;
  OpenAiTestServer& operator=(const OpenAiTestServer&) = delete;

  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

  void set_answer(AnswerFunction answer);   // default: "room <sample_seed>"
  void set_honour_n(bool honour);           // false: one choice whatever n asks, as Ollama
  void set_reverse_order(bool reverse);     // choices and embeddings listed last index first
  void set_delay(std::chrono::milliseconds delay);  // each request takes at least this long
  void fail_next(int count, Failure failure);
  void disable(const std::string& path);    // the endpoint answers 404, as a server without it

  int requests(const std::string& path) const;  // requests received at the path, failed ones too
  int total_requests() const;
  int max_concurrent() const;                   // most requests handled at once so far
  std::vector<nlohmann::json> bodies(const std::string& path) const;  // in arrival order
  std::vector<std::string> authorizations() const;  // the Authorization header of each request

  // The server's embedding of a text, before any normalization: a hashed bag of its bytes.
  static std::vector<float> embedding_of(const std::string& text);

 private:
  // Records the request, applies the pending failure or delay, then lets answer fill the response.
  void handle(const httplib::Request& request, httplib::Response& response,
              const std::function<void(const nlohmann::json& body, httplib::Response& response)>& answer);
  std::vector<std::string> choices(const std::string& prompt, const nlohmann::json& body) const;

  std::string model_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  int port_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable released_;
  bool stopping_ = false;
  AnswerFunction answer_;
  bool honour_n_ = true;
  bool reverse_ = false;
  std::chrono::milliseconds delay_{0};
  std::vector<Failure> failures_;  // the next requests' failures, front first
  std::set<std::string> disabled_;
  std::map<std::string, std::vector<nlohmann::json>> bodies_;
  std::vector<std::string> authorizations_;
  int in_flight_ = 0;
  int max_in_flight_ = 0;
};

// An AnswerCache in memory, as a map file keeps one.
class MemoryAnswerCache : public AnswerCache {
 public:
  std::optional<std::string> get(const std::string& key) override {
    std::lock_guard lock(mutex_);
    const auto found = entries_.find(key);
    return found == entries_.end() ? std::nullopt : std::optional<std::string>(found->second);
  }
  void put(const std::string& key, const std::string& value) override {
    std::lock_guard lock(mutex_);
    entries_[key] = value;
  }
  std::map<std::string, std::string> entries() const {
    std::lock_guard lock(mutex_);
    return entries_;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::string> entries_;
};

}  // namespace fmloc::test
