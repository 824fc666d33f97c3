#pragma once
// JSON over HTTP to language-model and embedding servers (OpenAI-compatible APIs: llama-server,
// Ollama, vLLM, OpenAI). Busy servers and lost connections are retried with exponential backoff;
// every other failure becomes a one-line fmloc::Error naming the server. The API key comes from the
// environment only and never appears in a message.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string>
#include <string_view>

namespace fmloc {

// The most a server's answer may be (after decompression), and so the most an answer cache keeps
// per entry (map/answer_cache.hpp): 64 MiB.
inline constexpr std::uint64_t kMaxServerAnswerBytes = std::uint64_t{64} << 20;

struct HttpOptions {
  double connect_timeout_s = 10;
  double read_timeout_s = 120;     // no byte of the answer for this long fails it (not retried: it would be as slow again)
  double deadline_s = 300;         // the whole request, answer included (0: none)
  std::uint64_t max_answer_bytes = kMaxServerAnswerBytes;  // an answer larger than this (after decompression) fails
  int max_retries = 5;             // retries after 429, 5xx and lost connections
  double initial_backoff_s = 0.5;  // the first wait, doubled for each retry
  double max_backoff_s = 30;       // cap on every wait, a server's Retry-After included
  int max_in_flight = 4;           // requests one client has open at once, over all threads
  // Not empty: every request fails with this message and nothing is sent, not even a connection,
  // and no API key is read (a server the user has not named in this run, only a map file).
  std::string refusal;
};

// FMLOC_LLM_API_KEY, else OPENAI_API_KEY; empty when neither is set.
std::string llm_api_key_from_env();

class HttpClient {
 public:
  // base_url: "http://host:port" or "https://...", optionally with a path prefix; a trailing "/v1"
  // or "/" is dropped, since the endpoint paths carry it. The API key is read from the environment
  // here. Throws fmloc::Error for a URL it cannot use or options out of range.
  HttpClient(std::string_view base_url, HttpOptions options);
  ~HttpClient();
  HttpClient(HttpClient&&) noexcept;
  HttpClient& operator=(HttpClient&&) noexcept;

  // The URL without the "/v1" and trailing "/": "http://127.0.0.1:8080".
  const std::string& base_url() const;
  const HttpOptions& options() const;

  // POSTs a JSON body to base_url() + path (path like "/v1/completions") and returns the body of
  // the 2xx answer. model is what the request asks for, named when the server answers 404. Thread
  // safe; waits while max_in_flight requests are open.
  std::string post_json(const std::string& path, const std::string& body, const std::string& model);
  // GETs base_url() + path, the same way.
  std::string get(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};


}  // namespace fmloc
