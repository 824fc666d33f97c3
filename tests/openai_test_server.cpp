#include "openai_test_server.hpp"

#include <httplib.h>
#include <zlib.h>

#include <algorithm>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace fmloc::test {

namespace {

using json = nlohmann::json;

constexpr std::int64_t kCreated = 1700000000;

int word_count(const std::string& text) {
  std::istringstream words(text);
  int count = 0;
  for (std::string word; words >> word;) ++count;
  return count;
}

// OpenAI's error body; llama-server and Ollama answer the same shape.
std::string error_body(const std::string& message, const std::string& type, const json& code) {
  return json{{"error", {{"message", message}, {"type", type}, {"param", nullptr}, {"code", code}}}}.dump();
}

bool is_string_field(const json& body, const char* name) { return body.contains(name) && body[name].is_string(); }

// 256 MiB of spaces in gzip form (about 250 kB): made once, with zlib.
const std::string& gzip_bomb() {
  static const std::string bomb = [] {
    z_stream z{};
    deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY);  // +16: a gzip header
    const std::string spaces(1 << 20, ' ');
    std::string out;
    char buffer[1 << 16];
    for (int mib = 0; mib <= 256; ++mib) {
      z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(spaces.data()));
      z.avail_in = mib < 256 ? static_cast<uInt>(spaces.size()) : 0;
      const int flush = mib < 256 ? Z_NO_FLUSH : Z_FINISH;
      do {
        z.next_out = reinterpret_cast<Bytef*>(buffer);
        z.avail_out = sizeof buffer;
        deflate(&z, flush);
        out.append(buffer, sizeof buffer - z.avail_out);
      } while (z.avail_out == 0);
    }
    deflateEnd(&z);
    return out;
  }();
  return bomb;
}

}  // namespace

OpenAiTestServer::OpenAiTestServer(std::string model)
    : model_(std::move(model)), server_(std::make_unique<httplib::Server>()) {
  answer_ = [](const std::string&, std::int64_t seed) { return "room " + std::to_string(seed); };
  // More worker threads than any test keeps in flight, so that a client's bound is what limits it.
  server_->new_task_queue = [] { return new httplib::ThreadPool(16); };

  const auto bad_request = [](httplib::Response& response, const std::string& message) {
    response.status = 400;
    response.set_content(error_body(message, "invalid_request_error", nullptr), "application/json");
  };

  server_->Post("/v1/completions", [this, bad_request](const httplib::Request& request, httplib::Response& response) {
    handle(request, response, [&](const json& body, httplib::Response& res) {
      if (!is_string_field(body, "prompt")) return bad_request(res, "prompt must be a string");
      const std::string prompt = body["prompt"].get<std::string>();
      const std::vector<std::string> texts = choices(prompt, body);
      json list = json::array();
      int completion_tokens = 0;
      for (std::size_t i = 0; i < texts.size(); ++i) {
        list.push_back({{"text", texts[i]}, {"index", i}, {"logprobs", nullptr}, {"finish_reason", "stop"}});
        completion_tokens += word_count(texts[i]);
      }
      if (std::lock_guard lock(mutex_); reverse_) std::reverse(list.begin(), list.end());
      const int prompt_tokens = word_count(prompt);
      res.set_content(json{{"id", "cmpl-fmloc-test"}, {"object", "text_completion"}, {"created", kCreated},
                           {"model", model_}, {"choices", list},
                           {"usage", {{"prompt_tokens", prompt_tokens}, {"completion_tokens", completion_tokens},
                                      {"total_tokens", prompt_tokens + completion_tokens}}}}
                          .dump(),
                      "application/json");
    });
  });

  server_->Post("/v1/chat/completions", [this, bad_request](const httplib::Request& request,
                                                            httplib::Response& response) {
    handle(request, response, [&](const json& body, httplib::Response& res) {
      if (!body.contains("messages") || !body["messages"].is_array() || body["messages"].empty() ||
          !body["messages"].back().is_object() || !is_string_field(body["messages"].back(), "content"))
        return bad_request(res, "messages must end with a message with text content");
      const std::string prompt = body["messages"].back()["content"].get<std::string>();
      const std::vector<std::string> texts = choices(prompt, body);
      json list = json::array();
      int completion_tokens = 0;
      for (std::size_t i = 0; i < texts.size(); ++i) {
        list.push_back({{"index", i},
                        {"message", {{"role", "assistant"}, {"content", texts[i]}}},
                        {"logprobs", nullptr},
                        {"finish_reason", "stop"}});
        completion_tokens += word_count(texts[i]);
      }
      if (std::lock_guard lock(mutex_); reverse_) std::reverse(list.begin(), list.end());
      const int prompt_tokens = word_count(prompt);
      res.set_content(json{{"id", "chatcmpl-fmloc-test"}, {"object", "chat.completion"}, {"created", kCreated},
                           {"model", model_}, {"choices", list},
                           {"usage", {{"prompt_tokens", prompt_tokens}, {"completion_tokens", completion_tokens},
                                      {"total_tokens", prompt_tokens + completion_tokens}}}}
                          .dump(),
                      "application/json");
    });
  });

  server_->Post("/v1/embeddings", [this, bad_request](const httplib::Request& request, httplib::Response& response) {
    handle(request, response, [&](const json& body, httplib::Response& res) {
      std::vector<std::string> inputs;
      if (is_string_field(body, "input")) {
        inputs.push_back(body["input"].get<std::string>());
      } else if (body.contains("input") && body["input"].is_array()) {
        for (const json& input : body["input"]) {
          if (!input.is_string()) return bad_request(res, "input must be strings");
          inputs.push_back(input.get<std::string>());
        }
      } else {
        return bad_request(res, "input must be a string or a list of strings");
      }
      json data = json::array();
      int tokens = 0;
      for (std::size_t i = 0; i < inputs.size(); ++i) {
        data.push_back({{"object", "embedding"}, {"embedding", embedding_of(inputs[i])}, {"index", i}});
        tokens += word_count(inputs[i]);
      }
      if (std::lock_guard lock(mutex_); reverse_) std::reverse(data.begin(), data.end());
      res.set_content(json{{"object", "list"}, {"data", data}, {"model", model_},
                           {"usage", {{"prompt_tokens", tokens}, {"total_tokens", tokens}}}}
                          .dump(),
                      "application/json");
    });
  });

  server_->Get("/v1/models", [this](const httplib::Request& request, httplib::Response& response) {
    handle(request, response, [&](const json&, httplib::Response& res) {
      const json model{{"id", model_}, {"object", "model"}, {"created", kCreated}, {"owned_by", "fmloc-test"}};
      res.set_content(json{{"object", "list"}, {"data", json::array({model})}}.dump(), "application/json");
    });
  });

  port_ = server_->bind_to_any_port("127.0.0.1");
  if (port_ <= 0) throw std::runtime_error("OpenAiTestServer: cannot bind a port on 127.0.0.1");
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  // stop() does nothing before the server runs, so the destructor waits for this.
  while (!server_->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

OpenAiTestServer::~OpenAiTestServer() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  released_.notify_all();
  server_->stop();
  thread_.join();
}

void OpenAiTestServer::handle(const httplib::Request& request, httplib::Response& response,
                              const std::function<void(const json& body, httplib::Response& response)>& answer) {
  const json body = json::parse(request.body, nullptr, false);
  std::optional<Failure> failure;
  std::chrono::milliseconds delay;
  bool disabled;
  {
    std::lock_guard lock(mutex_);
    bodies_[request.path].push_back(body.is_discarded() ? json() : body);
    authorizations_.push_back(request.get_header_value("Authorization"));
    max_in_flight_ = std::max(max_in_flight_, ++in_flight_);
    if (!failures_.empty()) {
      failure = failures_.front();
      failures_.erase(failures_.begin());
    }
    delay = delay_;
    disabled = disabled_.count(request.path) > 0;
  }
  struct Leave {
    OpenAiTestServer& server;
    ~Leave() {
      std::lock_guard lock(server.mutex_);
      --server.in_flight_;
    }
  } leave{*this};
  std::this_thread::sleep_for(delay);

  if (failure) {
    switch (*failure) {
      case Failure::TooManyRequests:
        response.status = 429;
        response.set_header("Retry-After", "1");
        response.set_content(error_body("Rate limit reached for requests", "requests", "rate_limit_exceeded"),
                             "application/json");
        return;
      case Failure::ServerError:
        response.status = 500;
        response.set_content(error_body("the model crashed", "server_error", 500), "application/json");
        return;
      case Failure::Unauthorized: {
        std::string token = request.get_header_value("Authorization");
        if (token.starts_with("Bearer ")) token.erase(0, 7);
        response.status = 401;
        response.set_content(error_body("Incorrect API key provided: " + token, "invalid_request_error",
                                        "invalid_api_key"),
                             "application/json");
        return;
      }
      case Failure::MalformedJson:
        response.set_content(R"({"id": "cmpl-fmloc-test", "choices": [{"text": "kitch)", "application/json");
        return;
      case Failure::DropConnection:
        // Promises 1000 bytes, sends a few and gives up: httplib then closes the connection.
        response.set_content_provider(1000, "application/json", [](std::size_t, std::size_t, httplib::DataSink& sink) {
          const std::string part = R"({"choices": [{"te)";
          sink.write(part.data(), part.size());
          return false;
        });
        return;
      case Failure::Hang: {
        std::unique_lock lock(mutex_);
        released_.wait_for(lock, std::chrono::seconds(5), [this] { return stopping_; });
        response.status = 503;
        return;
      }
      case Failure::GzipBomb:
        response.set_header("Content-Encoding", "gzip");
        response.set_content(gzip_bomb(), "application/json");
        return;
      case Failure::Trickle:
        response.set_chunked_content_provider("application/json", [this](std::size_t, httplib::DataSink& sink) {
          std::unique_lock lock(mutex_);
          if (released_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stopping_; })) return false;
          return sink.write(" ", 1);
        });
        return;
      case Failure::EscapeSequences:
        response.status = 500;
        response.set_content(error_body("\x1b]0;pwned\x07\x1b[2J\x1b[31mred", "server_error", 500), "application/json");
        return;
    }
  }
  if (disabled) {
    response.status = 404;
    return;
  }
  if (request.method == "POST") {
    if (!body.is_object()) {
      response.status = 400;
      response.set_content(error_body("the request body is not a JSON object", "invalid_request_error", nullptr),
                           "application/json");
      return;
    }
    if (!is_string_field(body, "model") || body["model"].get<std::string>() != model_) {
      response.status = 404;
      const std::string name = is_string_field(body, "model") ? body["model"].get<std::string>() : "";
      response.set_content(error_body("The model `" + name + "` does not exist or you do not have access to it.",
                                      "invalid_request_error", "model_not_found"),
                           "application/json");
      return;
    }
  }
  answer(body, response);
}

std::vector<std::string> OpenAiTestServer::choices(const std::string& prompt, const json& body) const {
  const int n = body.contains("n") && body["n"].is_number_integer() ? body["n"].get<int>() : 1;
  const std::int64_t seed =
      body.contains("seed") && body["seed"].is_number_integer() ? body["seed"].get<std::int64_t>() : 0;
  std::lock_guard lock(mutex_);
  std::vector<std::string> texts;
  for (int i = 0; i < (honour_n_ ? n : 1); ++i) texts.push_back(answer_(prompt, seed + i));
  return texts;
}

void OpenAiTestServer::set_answer(AnswerFunction answer) {
  std::lock_guard lock(mutex_);
  answer_ = std::move(answer);
}

void OpenAiTestServer::set_honour_n(bool honour) {
  std::lock_guard lock(mutex_);
  honour_n_ = honour;
}

void OpenAiTestServer::set_reverse_order(bool reverse) {
  std::lock_guard lock(mutex_);
  reverse_ = reverse;
}

void OpenAiTestServer::set_delay(std::chrono::milliseconds delay) {
  std::lock_guard lock(mutex_);
  delay_ = delay;
}

void OpenAiTestServer::fail_next(int count, Failure failure) {
  std::lock_guard lock(mutex_);
  failures_.insert(failures_.end(), count, failure);
}

void OpenAiTestServer::disable(const std::string& path) {
  std::lock_guard lock(mutex_);
  disabled_.insert(path);
}

int OpenAiTestServer::requests(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const auto found = bodies_.find(path);
  return found == bodies_.end() ? 0 : static_cast<int>(found->second.size());
}

int OpenAiTestServer::total_requests() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(authorizations_.size());
}

int OpenAiTestServer::max_concurrent() const {
  std::lock_guard lock(mutex_);
  return max_in_flight_;
}

std::vector<nlohmann::json> OpenAiTestServer::bodies(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const auto found = bodies_.find(path);
  return found == bodies_.end() ? std::vector<json>() : found->second;
}

std::vector<std::string> OpenAiTestServer::authorizations() const {
  std::lock_guard lock(mutex_);
  return authorizations_;
}

std::vector<float> OpenAiTestServer::embedding_of(const std::string& text) {
  std::vector<float> vector(8, 0.0f);
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    vector[byte % 8] += 1.0f + static_cast<float>(byte % 5);
  }
  return vector;
}

}  // namespace fmloc::test
