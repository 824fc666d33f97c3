#include "io/http.hpp"

#include <fmt/format.h>
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <strings.h>
#include <thread>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

using Clock = std::chrono::steady_clock;

std::pair<time_t, time_t> sec_usec(double seconds) {
  const auto us = static_cast<long long>(std::llround(std::max(seconds, 0.0) * 1e6));
  return {static_cast<time_t>(us / 1000000), static_cast<time_t>(us % 1000000)};
}

std::string describe(httplib::Error error) {
  switch (error) {
    case httplib::Error::Connection: return "connection refused or host unreachable";
    case httplib::Error::ConnectionTimeout: return "connection timed out";
    case httplib::Error::Read: return "the connection broke while reading";
    case httplib::Error::Write: return "the connection broke while writing";
    case httplib::Error::SSLConnection: return "TLS handshake failed";
    case httplib::Error::SSLLoadingCerts: return "cannot load the system's CA certificates";
    case httplib::Error::SSLServerVerification: return "the server's TLS certificate is not trusted";
    default: return fmt::format("HTTP client error: {}", httplib::to_string(error));
  }
}

// Stops a request from another thread once its deadline passes (httplib's timeouts are per read,
// so a server sending a byte now and then would otherwise hold the request forever).
class Watchdog {
 public:
  Watchdog(double seconds, httplib::Client& client) {
    if (seconds <= 0) return;
    thread_ = std::jthread([this, &client, seconds] {
      std::unique_lock lock(mutex_);
      if (!done_changed_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return done_; })) {
        fired_ = true;
        client.stop();
      }
    });
  }
  ~Watchdog() { finish(); }
  // Called once the request returned; true when the deadline had stopped it.
  bool finish() {
    {
      const std::lock_guard lock(mutex_);
      done_ = true;
    }
    done_changed_.notify_all();
    if (thread_.joinable()) thread_.join();
    return fired_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable done_changed_;
  bool done_ = false, fired_ = false;
  std::jthread thread_;
};

}  // namespace

std::string HttpResponse::header(std::string_view name) const {
  for (const auto& [key, value] : headers)
    if (key.size() == name.size() && ::strncasecmp(key.data(), name.data(), name.size()) == 0) return value;
  return "";
}

bool HttpResponse::has_header(std::string_view name) const {
  return std::any_of(headers.begin(), headers.end(), [&](const auto& h) {
    return h.first.size() == name.size() && ::strncasecmp(h.first.data(), name.data(), name.size()) == 0;
  });
}

struct HttpSession::Impl {
  HttpLimits limits;
  std::mutex mutex;
  std::map<std::string, std::vector<std::unique_ptr<httplib::Client>>> idle;  // by origin

  std::unique_ptr<httplib::Client> acquire(const Url& url) {
    {
      const std::lock_guard lock(mutex);
      auto& pool = idle[url.origin()];
      if (!pool.empty()) {
        std::unique_ptr<httplib::Client> client = std::move(pool.back());
        pool.pop_back();
        return client;
      }
    }
    auto client = std::make_unique<httplib::Client>(url.origin());
    if (!client->is_valid()) throw Error(fmt::format("{}: cannot open a connection to this URL", url.origin()));
    const auto [connect_s, connect_us] = sec_usec(limits.connect_timeout_s);
    const auto [stall_s, stall_us] = sec_usec(limits.stall_timeout_s);
    client->set_connection_timeout(connect_s, connect_us);
    client->set_read_timeout(stall_s, stall_us);
    client->set_write_timeout(stall_s, stall_us);
    client->set_follow_location(false);
    client->set_url_encode(false);  // targets come encoded (signed CDN URLs must stay as they are)
    client->set_decompress(limits.decompress);
    client->set_keep_alive(limits.keep_alive);
    return client;
  }

  void release(const Url& url, std::unique_ptr<httplib::Client> client) {
    if (!limits.keep_alive) return;
    const std::lock_guard lock(mutex);
    idle[url.origin()].push_back(std::move(client));
  }
};

HttpSession::HttpSession(HttpLimits limits) : impl_(std::make_unique<Impl>()) {
  if (!(limits.connect_timeout_s > 0) || !(limits.stall_timeout_s > 0) || !(limits.deadline_s >= 0))
    throw Error("HTTP timeouts must be positive");
  impl_->limits = limits;
}

HttpSession::~HttpSession() = default;
HttpSession::HttpSession(HttpSession&&) noexcept = default;
HttpSession& HttpSession::operator=(HttpSession&&) noexcept = default;

const HttpLimits& HttpSession::limits() const { return impl_->limits; }

HttpResult HttpSession::send(const HttpRequest& request, const HttpHeadersCallback& on_headers,
                             const HttpBodyCallback& on_body) {
  const HttpLimits& limits = impl_->limits;
  std::unique_ptr<httplib::Client> client = impl_->acquire(request.url);

  httplib::Request req;
  req.method = request.method;
  req.path = request.url.target();
  for (const auto& [name, value] : request.headers) req.headers.emplace(name, value);
  if (request.method == "POST") {
    req.body = request.body;
    req.headers.emplace("Content-Type", request.content_type);
  }
  HttpResult result;
  bool declined = false, too_large = false, stopped = false;
  std::uint64_t received = 0;
  Clock::time_point last_byte = Clock::now();
  req.response_handler = [&](const httplib::Response& res) {
    HttpResponse& r = result.response.emplace();
    r.status = res.status;
    r.reason = res.reason;
    for (const auto& [name, value] : res.headers) r.headers.emplace_back(name, value);
    last_byte = Clock::now();
    declined = on_headers && !on_headers(r);
    return !declined;
  };
  req.content_receiver = [&](const char* data, std::size_t size, std::uint64_t, std::uint64_t) {
    last_byte = Clock::now();
    received += size;
    if (limits.max_body_bytes > 0 && received > limits.max_body_bytes) {
      too_large = true;
      return false;
    }
    if (on_body) {
      stopped = !on_body(data, size);
      return !stopped;
    }
    // Grow as std::string would, but never past the cap: a bomb's answer then peaks below twice the
    // cap, even while the string moves to its larger buffer.
    std::string& body = result.response->body;
    if (limits.max_body_bytes > 0 && body.size() + size > body.capacity())
      body.reserve(std::min<std::uint64_t>(std::max(2 * body.capacity(), body.size() + size), limits.max_body_bytes));
    body.append(data, size);
    return true;
  };

  httplib::Response res;
  httplib::Error error = httplib::Error::Success;
  Watchdog watchdog(limits.deadline_s, *client);
  const bool sent = client->send(req, res, error);
  const bool deadline_passed = watchdog.finish();
  if (sent && !deadline_passed) {
    if (!result.response) {  // httplib called no handler (no body expected): take its response
      HttpResponse& r = result.response.emplace();
      r.status = res.status;
      r.reason = res.reason;
      for (const auto& [name, value] : res.headers) r.headers.emplace_back(name, value);
    }
    impl_->release(request.url, std::move(client));
    return result;
  }
  if (declined) return result;  // the caller has the status and headers it asked for
  if (deadline_passed) {
    result.failure = HttpFailure::Deadline;
    result.failure_text = fmt::format("no complete answer within {} s", limits.deadline_s);
  } else if (too_large) {
    result.failure = HttpFailure::TooLarge;
    result.failure_text = fmt::format("the answer is larger than {} bytes", limits.max_body_bytes);
  } else if (stopped) {
    result.failure = HttpFailure::StoppedByCaller;
    result.failure_text = "stopped";
  } else if (error == httplib::Error::Connection || error == httplib::Error::ConnectionTimeout) {
    result.failure = HttpFailure::Connect;
    result.failure_text = describe(error);
  } else if (error == httplib::Error::Read &&
             Clock::now() - last_byte >= std::chrono::duration<double>(0.9 * limits.stall_timeout_s)) {
    result.failure = HttpFailure::Stalled;
    result.failure_text = fmt::format("no data for {} s", limits.stall_timeout_s);
  } else if (error == httplib::Error::Read || error == httplib::Error::Write) {
    result.failure = error == httplib::Error::Read ? HttpFailure::LostReading : HttpFailure::LostSending;
    result.failure_text = describe(error);
  } else if (error == httplib::Error::SSLConnection || error == httplib::Error::SSLLoadingCerts ||
             error == httplib::Error::SSLServerVerification) {
    result.failure = HttpFailure::Tls;
    result.failure_text = describe(error);
  } else {
    result.failure = HttpFailure::Other;
    result.failure_text = describe(error);
  }
  return result;
}

}  // namespace fmloc
