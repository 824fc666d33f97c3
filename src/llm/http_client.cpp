#include "llm/http_client.hpp"

#include <fmt/format.h>
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <nlohmann/json.hpp>
#include <optional>
#include <semaphore>
#include <thread>
#include <vector>

#include "fmloc/error.hpp"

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
  const nlohmann::json json = nlohmann::json::parse(body, nullptr, false);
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
  return text;
}

// "host", "host:port" or "[v6 address]:port", the port a number up to 65535.
bool valid_host_port(std::string_view host_port) {
  std::string_view host = host_port;
  std::optional<std::string_view> port;
  if (host_port.starts_with('[')) {
    const std::size_t close = host_port.find(']');
    if (close == std::string_view::npos) return false;
    host = host_port.substr(0, close + 1);
    const std::string_view rest = host_port.substr(close + 1);
    if (!rest.empty() && rest[0] != ':') return false;
    if (!rest.empty()) port = rest.substr(1);
  } else if (const std::size_t colon = host_port.find(':'); colon != std::string_view::npos) {
    host = host_port.substr(0, colon);
    port = host_port.substr(colon + 1);
  }
  if (host.empty() || host.find_first_of(" @") != std::string_view::npos) return false;
  if (!port) return true;
  const auto digit = [](char c) { return c >= '0' && c <= '9'; };
  if (port->empty() || port->size() > 5 || !std::all_of(port->begin(), port->end(), digit)) return false;
  const int number = std::stoi(std::string(*port));
  return number >= 1 && number <= 65535;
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
  std::string scheme_host_port;  // what httplib connects to
  std::string prefix;            // a path before the endpoints, "" for most servers
  std::string base_url;
  HttpOptions options;
  std::string api_key;
  std::counting_semaphore<> slots;

  Impl(std::string_view url, HttpOptions opts)
      : options(opts), api_key(llm_api_key_from_env()), slots(opts.max_in_flight) {
    const std::size_t scheme_end = url.find("://");
    const std::string_view scheme = scheme_end == std::string_view::npos ? "" : url.substr(0, scheme_end);
    if (scheme != "http" && scheme != "https")
      throw Error(fmt::format("server URL \"{}\": expected http://host:port or https://host[:port]", url));
#ifndef CPPHTTPLIB_OPENSSL_SUPPORT
    if (scheme == "https")
      throw Error(
          fmt::format("server URL \"{}\": https needs cpp-httplib built with OpenSSL, and this one is not", url));
#endif
    const std::string_view rest = url.substr(scheme_end + 3);
    const std::size_t slash = rest.find('/');
    const std::string_view host_port = rest.substr(0, slash);
    std::string_view path = slash == std::string_view::npos ? "" : rest.substr(slash);
    if (!valid_host_port(host_port) || path.find_first_of("?#") != std::string_view::npos)
      throw Error(fmt::format("server URL \"{}\": expected http://host:port or https://host[:port]", url));
    while (path.ends_with('/')) path.remove_suffix(1);
    if (path.ends_with("/v1")) path.remove_suffix(3);
    while (path.ends_with('/')) path.remove_suffix(1);
    scheme_host_port = fmt::format("{}://{}", scheme, host_port);
    prefix = path;
    base_url = scheme_host_port + prefix;
  }

  // One try, holding one of the max_in_flight slots while it runs.
  Attempt send(const std::string& method, const std::string& path, const std::string& body, const std::string& model) {
    slots.acquire();
    struct Release {
      std::counting_semaphore<>& slots;
      ~Release() { slots.release(); }
    } release{slots};

    httplib::Client client(scheme_host_port);
    client.set_connection_timeout(microseconds(options.connect_timeout_s));
    client.set_read_timeout(microseconds(options.read_timeout_s));
    client.set_write_timeout(microseconds(options.read_timeout_s));
    httplib::Headers headers{{"Accept", "application/json"}};
    if (!api_key.empty()) headers.emplace("Authorization", "Bearer " + api_key);

    const std::string where = base_url + path;
    const auto start = std::chrono::steady_clock::now();
    const httplib::Result result = method == "POST" ? client.Post(prefix + path, headers, body, "application/json")
                                                    : client.Get(prefix + path, headers);
    const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    Attempt attempt;
    if (!result) {
      switch (result.error()) {
        case httplib::Error::Connection:
        case httplib::Error::ConnectionTimeout:
          attempt.error = fmt::format("cannot connect to {}", base_url);
          attempt.retryable = true;
          break;
        case httplib::Error::Read:
          // httplib reports a read timeout as a read error; the time taken tells them apart.
          if (elapsed_s >= 0.9 * options.read_timeout_s) {
            attempt.error = fmt::format("{}: no answer within {} s (the read timeout)", where, options.read_timeout_s);
          } else {
            attempt.error = fmt::format("{}: the connection was lost while reading the answer", where);
            attempt.retryable = true;
          }
          break;
        case httplib::Error::Write:
          attempt.error = fmt::format("{}: the connection was lost while sending the request", where);
          attempt.retryable = true;
          break;
        default:
          attempt.error = fmt::format("{}: request failed: {}", where, httplib::to_string(result.error()));
      }
      return attempt;
    }

    const int status = result->status;
    if (status >= 200 && status < 300) {
      attempt.body = result->body;
      return attempt;
    }
    const std::string said = server_message(result->body, api_key);
    const std::string status_text = fmt::format("{} {}", status, result->reason);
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
      attempt.retry_after_s = parse_retry_after(result->get_header_value("Retry-After"));
    }
    return attempt;
  }

  std::string request(const std::string& method, const std::string& path, const std::string& body,
                      const std::string& model) {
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

void for_each_parallel(std::size_t count, int max_parallel, const std::function<void(std::size_t)>& task) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::vector<std::exception_ptr> errors(count);
  const auto work = [&] {
    for (std::size_t i; !failed && (i = next++) < count;) {
      try {
        task(i);
      } catch (...) {
        errors[i] = std::current_exception();
        failed = true;
      }
    }
  };
  const std::size_t threads = std::min<std::size_t>(count, std::max(1, max_parallel));
  if (threads <= 1) {
    work();
  } else {
    std::vector<std::jthread> pool;
    for (std::size_t t = 0; t < threads; ++t) pool.emplace_back(work);
  }
  for (const std::exception_ptr& error : errors)
    if (error) std::rethrow_exception(error);
}

}  // namespace fmloc
