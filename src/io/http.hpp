#pragma once
// fmloc's one HTTP client, over cpp-httplib, for every server it talks to (language-model and
// embedding servers, the Hugging Face hub and its CDN). Every request is bounded: a connect
// timeout, a stall timeout (no byte for that long), an optional deadline for the whole request
// (enforced from a watchdog thread, so that a server trickling bytes cannot hold it), and an
// optional cap on the body after decompression (a gzip bomb stops at the cap).
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/url.hpp"

namespace fmloc {

struct HttpLimits {
  double connect_timeout_s = 10;
  double stall_timeout_s = 120;      // a read or write that waits this long fails
  double deadline_s = 0;             // the whole request, body included; 0: none
  std::uint64_t max_body_bytes = 0;  // of the body after decompression; 0: no cap
  bool decompress = true;            // gzip, deflate and brotli bodies are inflated
  bool keep_alive = false;           // keep one connection per origin open between requests
};

using HttpHeaders = std::vector<std::pair<std::string, std::string>>;

struct HttpRequest {
  std::string method = "GET";  // GET, HEAD or POST
  Url url;
  HttpHeaders headers;
  std::string body;  // POST only
  std::string content_type = "application/json";
};

struct HttpResponse {
  int status = 0;
  std::string reason;
  HttpHeaders headers;
  std::string body;  // empty when the body was streamed, declined or cut at the cap

  // The first value of a header (names compare without case), "" when absent.
  std::string header(std::string_view name) const;
  bool has_header(std::string_view name) const;
};

// Why a request got no complete answer.
enum class HttpFailure {
  None,
  Connect,         // refused, unreachable, or no connection within the connect timeout
  LostSending,     // the connection broke while the request was sent
  LostReading,     // the connection broke while the answer was read
  Stalled,         // no byte for stall_timeout_s
  Deadline,        // the whole request took longer than deadline_s
  TooLarge,        // the body passed max_body_bytes
  StoppedByCaller, // a body callback returned false
  Tls,             // handshake or certificate failure
  Other,
};

struct HttpResult {
  // The status and headers whenever they arrived (also after a failure while reading the body,
  // and when on_headers declined the body).
  std::optional<HttpResponse> response;
  HttpFailure failure = HttpFailure::None;
  std::string failure_text;  // what went wrong, for messages ("connection refused", ...)
  bool ok() const { return response && failure == HttpFailure::None; }
};

// Called once the status and headers arrived; false declines the body (the result keeps them).
using HttpHeadersCallback = std::function<bool(const HttpResponse&)>;
// Called with each piece of the body (after decompression); false stops the request.
using HttpBodyCallback = std::function<bool(const char* data, std::size_t size)>;

class HttpSession {
 public:
  explicit HttpSession(HttpLimits limits = {});
  ~HttpSession();
  HttpSession(HttpSession&&) noexcept;
  HttpSession& operator=(HttpSession&&) noexcept;

  const HttpLimits& limits() const;

  // Sends the request and reads the answer, into HttpResponse::body or, with on_body, piece by
  // piece. Redirects are not followed. Thread safe: concurrent requests use their own connections.
  HttpResult send(const HttpRequest& request, const HttpHeadersCallback& on_headers = {},
                  const HttpBodyCallback& on_body = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmloc
