#include "llm/http_client.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <optional>
#include <semaphore>
#include <thread>

#include "fmloc/core.hpp"
#include "io/json.hpp"
#include "io/text.hpp"
#include "io/http.hpp"
#include "io/url.hpp"

namespace fmloc {

namespace {

// The outcome of one try.
struct Attempt {
  std::optional<std::string> body;  // the answer's body, when it succeeded
  std::string error;                // else why not
  bool retryable = false;
  std::optional<double> retry_after_s;
};

std::chrono::microseconds microseconds(double seconds) {
  return std::chrono::microseconds(std::llround(seconds * 1e6));
}

// "Retry-After: 2" (seconds); the HTTP-date form is left to the backoff.
std::optional<double> parse_retry_after(const std::string& value) {
  if (value.empty()) return std::nullopt;
  char* end = nullptr;
  const double seconds = std::strtod(value.c_str(), &end);
  if (end == value.c_str() || *end != '\0' || !std::isfinite(seconds) || seconds < 0) return std::nullopt;
  return seconds;
}

// What the server says went wrong, on one line and short: OpenAI, llama-server and Ollama put it
// in error.message, vLLM in message; anything else is shown as sent. The API key is masked, in case
// a server echoes it.
std::string server_message(const std::string& body, const std::string& api_key) {
  std::string text = body;
  const nlohmann::json json = parse_json_or_discarded(body);
  if (json.is_object()) {
    const auto error = json.find("error");
    if (error != json.end() && error->is_object() && error->contains("message") && (*error)["message"].is_string())
      text = (*error)["message"].get<std::string>();
    else if (error != json.end() && error->is_string())
      text = error->get<std::string>();
    else if (json.contains("message") && json["message"].is_string())
      text = json["message"].get<std::string>();
  }
  if (!api_key.empty())
    for (std::size_t at; (at = text.find(api_key)) != std::string::npos;) text.replace(at, api_key.size(), "***");
  std::replace_if(text.begin(), text.end(), [](char c) { return c == '\n' || c == '\r' || c == '\t'; }, ' ');
  if (text.size() > 200) text = text.substr(0, 200) + "...";
  return printable(text);  // no terminal escape sequence of a server's reaches the user's terminal
}

bool mentions_model(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  return text.find("model") != std::string::npos;
}

}  // namespace

std::string llm_api_key_from_env() {
  for (const char* name : {"FMLOC_LLM_API_KEY", "OPENAI_API_KEY"}) {
    const char* value = std::getenv(name);
    if (value && *value) return value;
  }
  return {};
}

struct HttpClient::Impl {
  Url url;               // the server, its path prefix included
  std::string base_url;  // url without a trailing "/v1" or "/"
  HttpOptions options;
  std::string api_key;
  HttpSession session;
  std::counting_semaphore<> slots;

  Impl(std::string_view text, HttpOptions opts)
      : options(opts),
        api_key(opts.refusal.empty() ? llm_api_key_from_env() : ""),
        session({.connect_timeout_s = opts.connect_timeout_s,
                 .stall_timeout_s = opts.read_timeout_s,
                 .deadline_s = opts.deadline_s,
                 .max_body_bytes = opts.max_answer_bytes}),
        slots(opts.max_in_flight) {
    const auto bad = [&] {
      return Error(fmt::format("server URL \"{}\": expected http://host:port or https://host[:port]", text));
    };
    try {
      url = parse_url(text);
    } catch (const Error&) {
      throw bad();
    }
    if (!url.query.empty() || text.find_first_of("?#") != std::string_view::npos) throw bad();
#ifndef CPPHTTPLIB_OPENSSL_SUPPORT
    if (url.scheme == "https")
      throw Error(fmt::format("server URL \"{}\": https needs cpp-httplib built with OpenSSL, and this one is not", text));
#endif
    while (url.path.ends_with('/')) url.path.pop_back();
    if (url.path.ends_with("/v1")) url.path.resize(url.path.size() - 3);
    while (url.path.ends_with('/')) url.path.pop_back();
    base_url = url.str();
  }

  // One try, holding one of the max_in_flight slots while it runs.
  Attempt send(const std::string& method, const std::string& path, const std::string& body, const std::string& model) {
    slots.acquire();
    struct Release {
      std::counting_semaphore<>& slots;
      ~Release() { slots.release(); }
    } release{slots};

    HttpRequest request{.method = method, .url = url, .headers = {{"Accept", "application/json"}}, .body = body};
    request.url.path += path;
    if (!api_key.empty()) request.headers.emplace_back("Authorization", "Bearer " + api_key);
    const std::string where = base_url + path;
    const HttpResult result = session.send(request);

    Attempt attempt;
    switch (result.failure) {
      case HttpFailure::None: break;
      case HttpFailure::Connect:
        attempt.error = fmt::format("cannot connect to {}", base_url);
        attempt.retryable = true;
        return attempt;
      case HttpFailure::Stalled:
        attempt.error = fmt::format("{}: no answer within {} s (the read timeout)", where, options.read_timeout_s);
        return attempt;
      case HttpFailure::Deadline:
        attempt.error = fmt::format("{}: no complete answer within {} s (the request deadline)", where, options.deadline_s);
        return attempt;
      case HttpFailure::TooLarge:
        attempt.error = fmt::format("{}: the answer is larger than {} bytes", where, options.max_answer_bytes);
        return attempt;
      case HttpFailure::LostReading:
      case HttpFailure::LostSending:
        attempt.error = fmt::format("{}: the connection was lost while {}", where,
                                    result.failure == HttpFailure::LostReading ? "reading the answer" : "sending the request");
        attempt.retryable = true;
        return attempt;
      default:
        attempt.error = fmt::format("{}: request failed: {}", where, result.failure_text);
        return attempt;
    }

    const HttpResponse& response = *result.response;
    const int status = response.status;
    if (status >= 200 && status < 300) {
      attempt.body = response.body;
      return attempt;
    }
    const std::string said = server_message(response.body, api_key);
    const std::string status_text = fmt::format("{} {}", status, response.reason);
    const std::string detail = said.empty() ? "" : ": " + said;
    if (status == 401 || status == 403) {
      attempt.error = fmt::format("{}: {}: check FMLOC_LLM_API_KEY{}{}", base_url, status_text,
                                  api_key.empty() ? " (neither it nor OPENAI_API_KEY is set)" : "", detail);
    } else if (status == 404 && !model.empty() && mentions_model(said)) {
      attempt.error = fmt::format("model '{}' not found on {}{}", model, base_url, detail);
    } else if (status == 404) {
      attempt.error = model.empty() ? fmt::format("{}: {}: the server has no such endpoint", where, status_text)
                                    : fmt::format("{}: {}: the server has no such endpoint or no model '{}'{}", where,
                                                  status_text, model, detail);
    } else {
      attempt.error = fmt::format("{}: {}{}", where, status_text, detail);
      attempt.retryable = status == 429 || status >= 500;
      attempt.retry_after_s = parse_retry_after(response.header("Retry-After"));
    }
    return attempt;
  }

  std::string request(const std::string& method, const std::string& path, const std::string& body,
                      const std::string& model) {
    if (!options.refusal.empty()) throw Error(options.refusal);
    for (int retry = 0;; ++retry) {
      Attempt attempt = send(method, path, body, model);
      if (attempt.body) return std::move(*attempt.body);
      if (!attempt.retryable) throw Error(attempt.error);
      if (retry == options.max_retries)
        throw Error(fmt::format("{} (gave up after {} tries)", attempt.error, retry + 1));
      const double backoff_s = options.initial_backoff_s * std::pow(2.0, retry);
      const double wait_s = std::min(options.max_backoff_s, attempt.retry_after_s.value_or(backoff_s));
      std::this_thread::sleep_for(microseconds(wait_s));
    }
  }
};

HttpClient::HttpClient(std::string_view base_url, HttpOptions options) {
  const auto check = [&](bool ok, std::string_view what) {
    if (!ok) throw Error(fmt::format("server {}: {} is out of range", base_url, what));
  };
  check(options.connect_timeout_s > 0, fmt::format("connect timeout {} s", options.connect_timeout_s));
  check(options.read_timeout_s > 0, fmt::format("read timeout {} s", options.read_timeout_s));
  check(options.deadline_s >= 0, fmt::format("deadline {} s", options.deadline_s));
  check(options.max_retries >= 0, fmt::format("retries {}", options.max_retries));
  check(options.initial_backoff_s >= 0 && options.max_backoff_s >= 0, "backoff");
  check(options.max_in_flight >= 1, fmt::format("requests in flight {}", options.max_in_flight));
  impl_ = std::make_unique<Impl>(base_url, options);
}

HttpClient::~HttpClient() = default;
HttpClient::HttpClient(HttpClient&&) noexcept = default;
HttpClient& HttpClient::operator=(HttpClient&&) noexcept = default;

const std::string& HttpClient::base_url() const { return impl_->base_url; }
const HttpOptions& HttpClient::options() const { return impl_->options; }

std::string HttpClient::post_json(const std::string& path, const std::string& body, const std::string& model) {
  return impl_->request("POST", path, body, model);
}

std::string HttpClient::get(const std::string& path) { return impl_->request("GET", path, "", ""); }


}  // namespace fmloc
