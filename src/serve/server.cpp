// fmloc serve (server.hpp): routes, authentication, limits, trajectories, events and metrics.
#include "serve/server.hpp"

#include <fmt/format.h>
#include <httplib.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <cstdio>
#include <deque>
#include <list>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "fmloc/core.hpp"
#include "fmloc/options.hpp"
#include "fmloc/report.hpp"
#include "serve/page.hpp"
#include "serve/request.hpp"

namespace fmloc::serve {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr int kRetryAfterS = 1;
constexpr std::size_t kStoredSeqs = 1024;      // answers kept per trajectory for retried frames
constexpr std::size_t kEventBacklog = 256;     // events a slow viewer may fall behind by
constexpr std::uint64_t kMaxTokenFile = 4096;
constexpr const char* kCookie = "fmloc_token";
constexpr double kLatencyBuckets[] = {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};

// Set on the thread that answers a connection no worker could take: every request on it gets 503.
thread_local bool t_overflow = false;
thread_local Clock::time_point t_started;

// httplib's task queue bounded: `workers` threads and at most `queue` connections waiting. A
// connection beyond that is answered by the accepting thread itself, with 503 (its read timeout
// and the keep-alive count bound how long that holds up accepting).
class BoundedPool : public httplib::TaskQueue {
 public:
  BoundedPool(int workers, int queue) : workers_(workers), capacity_(queue) {
    for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
  }
  ~BoundedPool() override { shutdown(); }

  void enqueue(std::function<void()> fn) override {
    {
      std::unique_lock lock(mutex_);
      // Counted by the connections held, not by idle threads: a worker that is still starting is
      // not idle yet, and counting those sent connections to the accepting thread at start-up.
      if (static_cast<int>(jobs_.size()) + running_ < workers_ + capacity_) {
        jobs_.push_back(std::move(fn));
        cv_.notify_one();
        return;
      }
    }
    t_overflow = true;
    fn();
    t_overflow = false;
  }
  void shutdown() override {
    {
      std::unique_lock lock(mutex_);
      if (stopping_) return;
      stopping_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : threads_) t.join();
  }
  int waiting() {
    std::unique_lock lock(mutex_);
    return static_cast<int>(jobs_.size());
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> fn;
      {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;  // stopping, and every waiting connection answered
        fn = std::move(jobs_.front());
        jobs_.pop_front();
        ++running_;
      }
      fn();
      std::unique_lock lock(mutex_);
      --running_;
    }
  }

  const int workers_, capacity_;
  int running_ = 0;
  bool stopping_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;
};

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.starts_with("127.");
}

std::pair<std::string, int> split_listen(const std::string& listen) {
  const std::size_t colon = listen.rfind(':');
  std::string host = colon == std::string::npos ? "" : listen.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  int port = -1;
  if (colon != std::string::npos) {
    const std::string digits = listen.substr(colon + 1);
    if (!digits.empty() && digits.size() <= 5 && digits.find_first_not_of("0123456789") == std::string::npos)
      port = std::stoi(digits);
  }
  if (host.empty() || port < 0 || port > 65535)
    throw Error(fmt::format("ServeOptions::listen must be HOST:PORT, not '{}'", printable(listen)));
  return {host, port};
}

std::string read_token(const std::filesystem::path& file) {
  std::string token = read_file(file, kMaxTokenFile);
  token = token.substr(0, token.find_first_of("\r\n"));
  while (!token.empty() && (token.back() == ' ' || token.back() == '\t')) token.pop_back();
  if (token.empty()) throw Error(file.string() + ": the token file's first line is empty");
  return token;
}

bool equal_in_constant_time(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() != b.size();
  for (std::size_t i = 0; i < a.size(); ++i) diff |= a[i] ^ b[i % std::max<std::size_t>(b.size(), 1)];
  return diff == 0;
}

std::string random_id() {
  std::random_device device;
  return fmt::format("{:08x}{:08x}", device(), device());
}

void answer_error(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(json{{"error", printable(message)}}.dump(), "application/json");
  if (status == 503) res.set_header("Retry-After", std::to_string(kRetryAfterS));
}

void answer_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

json pose_json(const std::optional<Pose>& pose) {
  if (!pose) return nullptr;
  return {{"t", pose->t}, {"q", pose->q}};
}

json localization_json(const Localization& l) {
  json objects = json::array(), matches = json::array();
  for (const DetectedObject& o : l.objects) objects.push_back({{"label", o.label}, {"score", o.score}});
  for (const ReferenceMatch& m : l.matches)
    matches.push_back({{"reference", m.reference}, {"pose", pose_json(m.pose)}, {"score", m.score},
                       {"s_obj", m.object_score}, {"s_room", m.room_score}});
  return {{"room", l.room}, {"objects", objects}, {"matches", matches}};
}

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The route a path belongs to, for the metrics (never the path itself: ids and names would make
// every request a series of its own).
std::string route_of(const std::string& path) {
  static const std::pair<std::regex, const char*> kRoutes[] = {
      {std::regex("/v1/trajectories/[^/]+/frames"), "/v1/trajectories/{id}/frames"},
      {std::regex("/v1/trajectories/[^/]+/thumbnail"), "/v1/trajectories/{id}/thumbnail"},
      {std::regex("/v1/trajectories/[^/]+"), "/v1/trajectories/{id}"},
      {std::regex("/v1/frames/.+/thumbnail"), "/v1/frames/{name}/thumbnail"},
  };
  static const std::set<std::string> kFixed = {"/", "/healthz", "/metrics", "/v1/localize", "/v1/trajectories",
                                               "/v1/map", "/v1/search", "/v1/events", "/v1/openapi.json"};
  if (kFixed.contains(path)) return path;
  for (const auto& [pattern, name] : kRoutes)
    if (std::regex_match(path, pattern)) return name;
  return "other";
}

class Metrics {
 public:
  void record(const std::string& method, const std::string& route, int status, double seconds) {
    const std::lock_guard lock(mutex_);
    ++requests_[{method, route, status}];
    std::size_t b = 0;
    while (b < std::size(kLatencyBuckets) && seconds > kLatencyBuckets[b]) ++b;
    ++buckets_[b];
    sum_ += seconds;
    ++count_;
  }
  std::string text(int queue_depth, int trajectories, int subscribers, const std::string& model) const {
    const std::lock_guard lock(mutex_);
    std::string out = "# HELP fmloc_requests_total Requests answered, by method, route and status.\n"
                      "# TYPE fmloc_requests_total counter\n";
    for (const auto& [key, n] : requests_)
      out += fmt::format("fmloc_requests_total{{method=\"{}\",route=\"{}\",status=\"{}\"}} {}\n", std::get<0>(key),
                         std::get<1>(key), std::get<2>(key), n);
    out += "# HELP fmloc_request_duration_seconds Time from the request's headers to its answer.\n"
           "# TYPE fmloc_request_duration_seconds histogram\n";
    std::uint64_t cumulative = 0;
    for (std::size_t b = 0; b < std::size(kLatencyBuckets); ++b) {
      cumulative += buckets_[b];
      out += fmt::format("fmloc_request_duration_seconds_bucket{{le=\"{}\"}} {}\n", kLatencyBuckets[b], cumulative);
    }
    out += fmt::format("fmloc_request_duration_seconds_bucket{{le=\"+Inf\"}} {}\n", count_);
    out += fmt::format("fmloc_request_duration_seconds_sum {}\nfmloc_request_duration_seconds_count {}\n", sum_, count_);
    out += fmt::format("# HELP fmloc_queue_depth Connections waiting for a worker.\n# TYPE fmloc_queue_depth gauge\n"
                       "fmloc_queue_depth {}\n", queue_depth);
    out += fmt::format("# HELP fmloc_trajectories Live trajectories.\n# TYPE fmloc_trajectories gauge\n"
                       "fmloc_trajectories {}\n", trajectories);
    out += fmt::format("# HELP fmloc_event_subscribers Open /v1/events streams.\n# TYPE fmloc_event_subscribers gauge\n"
                       "fmloc_event_subscribers {}\n", subscribers);
    std::string label = json(model).dump();  // a JSON string is a valid Prometheus label value
    out += fmt::format("# HELP fmloc_model_loaded The model the map names, loaded.\n# TYPE fmloc_model_loaded gauge\n"
                       "fmloc_model_loaded{{model={}}} 1\n", label);
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::uint64_t buckets_[std::size(kLatencyBuckets) + 1] = {};
  double sum_ = 0;
  std::uint64_t count_ = 0;
};

struct TrajectoryEntry {
  std::string id;
  std::shared_ptr<const Localizer> localizer;  // outlives the Trajectory (declared before it)
  std::unique_ptr<Trajectory> trajectory;
  MatchMode mode;
  std::mutex mutex;  // frames take turns, so that a retried seq is seen
  Clock::time_point last_used;
  std::map<std::uint64_t, std::string> answer_of_seq;
  json frames = json::array();
  std::string thumbnail;  // the last frame's, kept while someone watches
};

struct Subscriber {
  std::deque<std::string> events;
  bool dropped = false;
};

}  // namespace

struct Server::Impl {
  Map map;
  LocalizerOptions base;
  ServeOptions options;
  std::string token, host;
  int port = 0;
  std::vector<Frame> frames;
  std::map<std::string, std::size_t> frame_of_name;
  httplib::Server http;
  BoundedPool* pool = nullptr;  // owned by http
  Metrics metrics;
  std::atomic<bool> stopping{false};

  std::mutex localizers_mutex;  // creating one loads the model: one at a time
  std::list<std::pair<std::string, std::shared_ptr<const Localizer>>> localizers;  // most recent first
  std::shared_ptr<const Localizer> default_localizer;

  std::mutex trajectories_mutex;
  std::map<std::string, std::shared_ptr<TrajectoryEntry>> trajectories;
  std::condition_variable janitor_cv;
  std::thread janitor;

  std::mutex events_mutex;
  std::condition_variable events_cv;
  std::list<std::shared_ptr<Subscriber>> subscribers;
  std::deque<std::string> recent;  // the last events, which a new viewer gets first
  std::atomic<int> subscriber_count{0};

  Impl(const Map& m, const LocalizerOptions& l, const ServeOptions& o) : map(m), base(l), options(o) {}

  std::shared_ptr<const Localizer> localizer_for(const LocalizerOptions& wanted) {
    std::string key;
    for (const auto& row : option_table<LocalizerOptions>().rows)
      if (std::ranges::find(kLocalizeParameters, row.field) != std::end(kLocalizeParameters))
        key += row.field + "=" + show_option(row.get(wanted)) + "&";
    const std::lock_guard lock(localizers_mutex);
    for (auto it = localizers.begin(); it != localizers.end(); ++it)
      if (it->first == key) {
        localizers.splice(localizers.begin(), localizers, it);
        return it->second;
      }
    auto made = std::make_shared<const Localizer>(map, wanted);
    if (!default_localizer) default_localizer = made;  // the first, kept whatever else comes
    localizers.emplace_front(key, made);
    if (localizers.size() > static_cast<std::size_t>(options.localizer_variants) + 1) localizers.pop_back();
    return made;
  }

  void publish(const json& event) {
    const std::string text = "data: " + event.dump() + "\n\n";
    const std::lock_guard lock(events_mutex);
    if (recent.size() >= kEventBacklog) recent.pop_front();
    recent.push_back(text);
    for (const auto& s : subscribers) {
      if (s->events.size() >= kEventBacklog) {
        s->events.pop_front();
        s->dropped = true;
      }
      s->events.push_back(text);
    }
    events_cv.notify_all();
  }

  bool watched() const { return subscriber_count.load() > 0; }

  // The event of a localized frame, with the position of its best match.
  json event_of(const json& answer, const std::string& trajectory, std::size_t frame) const {
    json event = answer;
    event.erase("timings_ms");
    event["trajectory"] = trajectory.empty() ? json(nullptr) : json(trajectory);
    event["frame"] = frame;
    return event;
  }

  // ---- Authentication ----

  // Whether the Host (and Origin, when sent) name this server: a page elsewhere, or a DNS name
  // rebound to loopback, cannot use the cookie or the token-less loopback server.
  bool same_origin(const httplib::Request& req) const {
    const std::string host_header = req.get_header_value("Host");
    std::set<std::string> allowed = {fmt::format("{}:{}", host, port), fmt::format("[{}]:{}", host, port)};
    if (is_loopback(host))
      for (const char* name : {"localhost", "127.0.0.1", "[::1]"}) allowed.insert(fmt::format("{}:{}", name, port));
    if (!allowed.contains(host_header)) return false;
    if (!req.has_header("Origin")) return true;
    return req.get_header_value("Origin") == "http://" + host_header;
  }

  std::string cookie_token(const httplib::Request& req) const {
    const std::string cookies = req.get_header_value("Cookie");
    const std::string prefix = std::string(kCookie) + "=";
    for (std::size_t at = 0; at < cookies.size();) {
      std::size_t end = cookies.find(';', at);
      if (end == std::string::npos) end = cookies.size();
      std::string_view part(cookies.data() + at, end - at);
      while (part.starts_with(' ')) part.remove_prefix(1);
      if (part.starts_with(prefix)) return std::string(part.substr(prefix.size()));
      at = end + 1;
    }
    return "";
  }

  // Empty when the request may go on, else why not (401, or 403 for another origin).
  std::pair<int, std::string> refusal(const httplib::Request& req) const {
    const std::string authorization = req.get_header_value("Authorization");
    if (authorization.starts_with("Bearer ")) {
      if (!token.empty() && equal_in_constant_time(authorization.substr(7), token)) return {0, ""};
      return {401, "wrong token"};
    }
    if (!same_origin(req)) return {403, "the Host or Origin header names another site"};
    if (token.empty()) return {0, ""};
    const std::string cookie = cookie_token(req);
    if (cookie.empty()) return {401, "a token is needed: Authorization: Bearer TOKEN, or open /?token=TOKEN"};
    if (!equal_in_constant_time(cookie, token)) return {401, "wrong token"};
    return {0, ""};
  }

  // ---- Routes ----

  void health(const httplib::Request&, httplib::Response& res) { answer_json(res, 200, {{"status", "ok"}}); }

  static void require_image(const httplib::Request& req) {
    const std::string type = req.get_header_value("Content-Type");
    const std::string base = type.substr(0, type.find(';'));
    if (base != "image/jpeg" && base != "image/png")
      throw HttpError(415, fmt::format("the body must be image/jpeg or image/png, not '{}'", printable(type)));
    if (req.body.empty()) throw HttpError(400, "the body is empty: it must be the frame's JPEG or PNG bytes");
  }

  struct HttpError : Error {
    HttpError(int s, const std::string& message) : Error(message), status(s) {}
    int status;
  };

  static ImageInput frame_of(const httplib::Request& req) {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(req.body.data());
    return ImageInput::encoded(std::span(bytes, req.body.size()), "the request's image");
  }

  template <class F>
  static Localization localized(F&& localize) {
    try {
      return localize();
    } catch (const Error& e) {
      throw HttpError(422, e.what());
    }
  }

  void localize(const httplib::Request& req, httplib::Response& res) {
    require_image(req);
    Parameters parameters(req.params.begin(), req.params.end());
    const auto start = Clock::now();
    const std::shared_ptr<const Localizer> localizer = localizer_for(with_parameters(base, parameters));
    const ImageInput frame = frame_of(req);
    const Localization l = localized([&] { return localizer->localize(frame); });
    json answer = localization_json(l);
    answer["timings_ms"] = {{"localize", ms_since(start)}, {"request", ms_since(t_started)}};
    publish(event_of(answer, "", 0));
    answer_json(res, 200, answer);
  }

  void expire_idle() {
    const auto now = Clock::now();
    const auto idle = std::chrono::duration<double>(options.trajectory_idle_s);
    const std::lock_guard lock(trajectories_mutex);
    std::erase_if(trajectories, [&](const auto& item) {
      // One busy with a frame is in use, not idle (and waiting for it would stall every lookup).
      const std::unique_lock entry_lock(item.second->mutex, std::try_to_lock);
      return entry_lock.owns_lock() && now - item.second->last_used > idle;
    });
  }

  void create_trajectory(const httplib::Request& req, httplib::Response& res) {
    const TrajectoryRequest wanted = parse_trajectory_request(req.body, base.mode);
    LocalizerOptions localizer_options = base;
    localizer_options.mode = wanted.mode;
    auto entry = std::make_shared<TrajectoryEntry>();
    entry->localizer = localizer_for(localizer_options);
    entry->trajectory = std::make_unique<Trajectory>(*entry->localizer, wanted.options);
    entry->mode = wanted.mode;
    entry->last_used = Clock::now();
    expire_idle();
    {
      const std::lock_guard lock(trajectories_mutex);
      if (trajectories.size() >= static_cast<std::size_t>(options.max_trajectories))
        throw HttpError(503, fmt::format("{} trajectories are live, the most there may be; DELETE one or wait for "
                                         "one to expire", trajectories.size()));
      do entry->id = random_id();
      while (trajectories.contains(entry->id));
      trajectories[entry->id] = entry;
    }
    answer_json(res, 201, {{"id", entry->id}});
  }

  std::shared_ptr<TrajectoryEntry> trajectory_of(const httplib::Request& req) {
    const std::string id = req.matches[1];
    const std::lock_guard lock(trajectories_mutex);
    const auto it = trajectories.find(id);
    if (it == trajectories.end()) throw HttpError(404, fmt::format("no trajectory {}", id));
    return it->second;
  }

  void trajectory_frame(const httplib::Request& req, httplib::Response& res) {
    const std::shared_ptr<TrajectoryEntry> entry = trajectory_of(req);
    std::optional<std::uint64_t> seq;
    for (const auto& [name, value] : req.params) {
      if (name != "seq") throw BadRequest(fmt::format("unknown parameter {} (allowed: seq)", printable(name)));
      if (seq) throw BadRequest("parameter seq given twice");
      seq = parse_seq(value);
    }
    require_image(req);
    const std::lock_guard lock(entry->mutex);
    entry->last_used = Clock::now();
    if (seq)
      if (const auto it = entry->answer_of_seq.find(*seq); it != entry->answer_of_seq.end()) {
        res.set_content(it->second, "application/json");
        return;
      }
    const auto start = Clock::now();
    const ImageInput frame = frame_of(req);
    const Localization l = localized([&] { return entry->trajectory->localize(frame); });
    json answer = localization_json(l);
    answer["frame"] = entry->frames.size();
    if (seq) answer["seq"] = *seq;
    answer["timings_ms"] = {{"localize", ms_since(start)}, {"request", ms_since(t_started)}};
    entry->frames.push_back(answer);
    const std::string body = answer.dump();
    if (seq) {
      entry->answer_of_seq[*seq] = body;
      if (entry->answer_of_seq.size() > kStoredSeqs) entry->answer_of_seq.erase(entry->answer_of_seq.begin());
    }
    publish(event_of(answer, entry->id, entry->frames.size() - 1));
    if (watched()) {
      try {
        entry->thumbnail = thumbnail_jpeg(frame.bytes(), "the request's image", kThumbnailHeight,
                                          entry->localizer->options().engine.max_image_pixels);
      } catch (const Error&) {
        entry->thumbnail.clear();  // it decoded for the model; a viewer then shows no picture
      }
    }
    res.set_content(body, "application/json");
  }

  void get_trajectory(const httplib::Request& req, httplib::Response& res) {
    const std::shared_ptr<TrajectoryEntry> entry = trajectory_of(req);
    const std::lock_guard lock(entry->mutex);
    entry->last_used = Clock::now();
    const TrajectoryOptions& o = entry->trajectory->options();
    answer_json(res, 200,
                {{"id", entry->id},
                 {"mode", match_mode_name(entry->mode)},
                 {"filter", sequence_filter_name(o.filter)},
                 {"filter_motion_m", entry->trajectory->filter_motion()},
                 {"frames", entry->frames}});
  }

  void delete_trajectory(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const std::lock_guard lock(trajectories_mutex);
    if (!trajectories.erase(id)) throw HttpError(404, fmt::format("no trajectory {}", id));
    res.status = 204;
  }

  void trajectory_thumbnail(const httplib::Request& req, httplib::Response& res) {
    const std::shared_ptr<TrajectoryEntry> entry = trajectory_of(req);
    const std::lock_guard lock(entry->mutex);
    if (entry->thumbnail.empty()) throw HttpError(404, "no frame of this trajectory has been seen by a viewer yet");
    res.set_content(entry->thumbnail, "image/jpeg");
  }

  void get_map(const httplib::Request&, httplib::Response& res) {
    json out_frames = json::array();
    std::set<std::string> rooms;
    std::array<double, 3> low{}, high{};
    bool posed = false;
    for (const Frame& f : frames) {
      out_frames.push_back({{"name", f.name}, {"pose", pose_json(f.pose)}, {"room", f.room ? json(*f.room) : json(nullptr)}});
      if (f.room) rooms.insert(*f.room);
      if (!f.pose) continue;
      for (int a = 0; a < 3; ++a) {
        low[a] = posed ? std::min(low[a], f.pose->t[a]) : f.pose->t[a];
        high[a] = posed ? std::max(high[a], f.pose->t[a]) : f.pose->t[a];
      }
      posed = true;
    }
    answer_json(res, 200,
                {{"model", map.model()},
                 {"frames", out_frames},
                 {"rooms", rooms},
                 {"extent", posed ? json{{"min", low}, {"max", high}} : json(nullptr)}});
  }

  // The text's ranking with the model the server loaded: search_json's object for it.
  void search(const httplib::Request& req, httplib::Response& res) {
    const SearchRequest wanted = parse_search_request(Parameters(req.params.begin(), req.params.end()));
    const std::vector<SearchResult> results = default_localizer->search(std::span(&wanted.text, 1), wanted.options);
    answer_json(res, 200, json::parse(search_json(results)).at(0));
  }

  void frame_thumbnail(const httplib::Request& req, httplib::Response& res) {
    // The name from the target as sent: httplib's decoded path has lost which '/' were %2F.
    const std::string target = req.target.substr(0, req.target.find('?'));
    constexpr std::string_view kPrefix = "/v1/frames/", kSuffix = "/thumbnail";
    const std::optional<std::string> name =
        target.starts_with(kPrefix) && target.ends_with(kSuffix) && target.size() > kPrefix.size() + kSuffix.size()
            ? percent_decode(std::string_view(target).substr(kPrefix.size(), target.size() - kPrefix.size() - kSuffix.size()))
            : std::nullopt;
    if (!name) throw BadRequest("the frame name has a bad %-escape or a NUL");
    const auto it = frame_of_name.find(*name);
    if (it == frame_of_name.end()) throw HttpError(404, fmt::format("no frame {} in the map", *name));
    const Frame& frame = frames[it->second];
    std::error_code ec;
    const std::filesystem::path folder = options.image_folder;
    if (!std::filesystem::is_regular_file(frame.image, ec) || !image_inside(frame.image, std::span(&folder, 1)))
      throw HttpError(404, fmt::format("frame {}'s image is not inside the reference folder (--reference) or not on disk",
                                       *name));
    const std::string bytes = read_file(frame.image, options.max_body_bytes);
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    try {
      res.set_content(thumbnail_jpeg(std::span(data, bytes.size()), frame.image.string(), kThumbnailHeight,
                                     base.engine.max_image_pixels),
                      "image/jpeg");
    } catch (const Error& e) {
      throw HttpError(422, e.what());
    }
  }

  void events(const httplib::Request&, httplib::Response& res) {
    if (subscriber_count.fetch_add(1) >= options.max_subscribers) {
      subscriber_count.fetch_sub(1);
      throw HttpError(503, fmt::format("{} viewers are watching, the most there may be", options.max_subscribers));
    }
    auto me = std::make_shared<Subscriber>();
    {
      const std::lock_guard lock(events_mutex);
      me->events = recent;
      subscribers.push_back(me);
    }
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, me](std::size_t, httplib::DataSink& sink) {
          std::unique_lock lock(events_mutex);
          events_cv.wait_for(lock, std::chrono::seconds(1), [&] { return stopping || !me->events.empty(); });
          if (stopping) {
            lock.unlock();
            sink.done();
            return true;
          }
          std::string out = me->events.empty() ? ": keep-alive\n\n" : "";
          if (me->dropped) out += "event: dropped\ndata: {}\n\n";
          me->dropped = false;
          for (const std::string& e : me->events) out += e;
          me->events.clear();
          lock.unlock();
          return sink.write(out.data(), out.size());
        },
        [this, me](bool) {
          const std::lock_guard lock(events_mutex);
          subscribers.remove(me);
          subscriber_count.fetch_sub(1);
        });
  }

  void page(const httplib::Request& req, httplib::Response& res) {
    if (req.has_param("token")) {
      if (token.empty() || !equal_in_constant_time(req.get_param_value("token"), token))
        throw HttpError(401, "wrong token");
      res.set_header("Set-Cookie", fmt::format("{}={}; Path=/; HttpOnly; SameSite=Strict", kCookie, token));
      res.set_redirect("/", 303);
      return;
    }
    if (const auto [status, why] = refusal(req); status) throw HttpError(status, why);
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src 'self'");
    res.set_content(std::string(page_html()), "text/html; charset=utf-8");
  }

  void metrics_text(const httplib::Request&, httplib::Response& res) {
    std::size_t live = 0;
    {
      const std::lock_guard lock(trajectories_mutex);
      live = trajectories.size();
    }
    res.set_content(metrics.text(pool->waiting(), static_cast<int>(live), subscriber_count.load(), map.model()),
                    "text/plain; version=0.0.4");
  }

  // A handler that answers every fmloc::Error as {"error": ...} with its status.
  template <class Method>
  httplib::Server::Handler handle(Method method) {
    return [this, method](const httplib::Request& req, httplib::Response& res) {
      try {
        (this->*method)(req, res);
      } catch (const HttpError& e) {
        answer_error(res, e.status, e.what());
      } catch (const BadRequest& e) {
        answer_error(res, 400, e.what());
      } catch (const Error& e) {
        answer_error(res, 400, e.what());
      } catch (const std::exception& e) {
        answer_error(res, 500, e.what());
      }
    };
  }

  void routes() {
    http.Get("/healthz", handle(&Impl::health));
    http.Get("/", handle(&Impl::page));
    http.Post("/v1/localize", handle(&Impl::localize));
    http.Post("/v1/trajectories", handle(&Impl::create_trajectory));
    http.Post(R"(/v1/trajectories/([^/]+)/frames)", handle(&Impl::trajectory_frame));
    http.Get(R"(/v1/trajectories/([^/]+)/thumbnail)", handle(&Impl::trajectory_thumbnail));
    http.Get(R"(/v1/trajectories/([^/]+))", handle(&Impl::get_trajectory));
    http.Delete(R"(/v1/trajectories/([^/]+))", handle(&Impl::delete_trajectory));
    http.Get("/v1/map", handle(&Impl::get_map));
    http.Get("/v1/search", handle(&Impl::search));
    http.Get(R"(/v1/frames/(.+)/thumbnail)", handle(&Impl::frame_thumbnail));
    http.Get("/v1/events", handle(&Impl::events));
    http.Get("/v1/openapi.json", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(std::string(openapi_json()), "application/json");
    });
    http.Get("/metrics", handle(&Impl::metrics_text));

    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      t_started = Clock::now();
      if (t_overflow) {
        answer_error(res, 503, "every worker is busy and the queue is full; retry");
        return httplib::Server::HandlerResponse::Handled;
      }
      if (req.path == "/healthz" || req.path == "/") return httplib::Server::HandlerResponse::Unhandled;
      if (const auto [status, why] = refusal(req); status) {
        answer_error(res, status, why);
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    // What httplib answers itself (404 of no route, 413, 400 of a broken request) gets the JSON body too.
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      const char* why = res.status == 404   ? "no such route"
                        : res.status == 413 ? "the body is too large"
                        : res.status == 405 ? "method not allowed"
                                            : "bad request";
      answer_error(res, res.status, why);
    });
    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      metrics.record(req.method, route_of(req.path), res.status,
                     std::chrono::duration<double>(Clock::now() - t_started).count());
    });
  }
};

Server::Server(const Map& map, const LocalizerOptions& localizer, const ServeOptions& options)
    : impl_(std::make_unique<Impl>(map, localizer, options)) {
  Impl& s = *impl_;
  check_serve_options(options);
  int port = 0;
  std::tie(s.host, port) = split_listen(options.listen);
  if (!options.token_file.empty()) s.token = read_token(options.token_file);
  s.frames = map.frames();
  for (std::size_t i = 0; i < s.frames.size(); ++i) s.frame_of_name.emplace(s.frames[i].name, i);
  s.localizer_for(localizer);  // the model, loaded before the first request
  s.http.new_task_queue = [&s] { return s.pool = new BoundedPool(s.options.workers, s.options.queue); };
  s.http.set_payload_max_length(options.max_body_bytes);
  const auto seconds = [](double t) {
    return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::duration<double>(t));
  };
  s.http.set_read_timeout(seconds(options.read_timeout_s));
  s.http.set_write_timeout(seconds(options.write_timeout_s));
  s.http.set_keep_alive_timeout(2);
  s.routes();
  s.port = port == 0 ? s.http.bind_to_any_port(s.host) : (s.http.bind_to_port(s.host, port) ? port : -1);
  if (s.port < 0) throw Error(fmt::format("cannot listen on {}: {}", printable(options.listen), std::strerror(errno)));
}

Server::~Server() {
  stop();
  if (impl_->janitor.joinable()) impl_->janitor.join();
}

int Server::port() const { return impl_->port; }

void Server::run() {
  Impl& s = *impl_;
  s.janitor = std::thread([&s] {
    std::mutex m;
    std::unique_lock lock(m);
    while (!s.stopping) {
      s.janitor_cv.wait_for(lock, std::chrono::seconds(1));
      s.expire_idle();
    }
  });
  s.http.listen_after_bind();
  s.janitor_cv.notify_all();
  s.janitor.join();
}

void Server::stop() {
  Impl& s = *impl_;
  s.stopping = true;
  {
    const std::lock_guard lock(s.events_mutex);
    s.events_cv.notify_all();
  }
  s.janitor_cv.notify_all();
  s.http.stop();
}

void check_serve_options(const ServeOptions& options) {
  options.check();
  if (options.token_file.empty() && !is_loopback(split_listen(options.listen).first))
    throw Error(fmt::format("ServeOptions::listen {} is beyond loopback: a token file (ServeOptions::token_file) is "
                            "required there, and a TLS proxy in front (the token travels in clear)",
                            printable(options.listen)));
}

void block_stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

void run_until_signal(Server& server) {
  std::thread serving([&server] { server.run(); });
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  int signal = 0;
  sigwait(&set, &signal);
  std::fprintf(stderr, "serve: %s, stopping\n", signal == SIGTERM ? "SIGTERM" : "SIGINT");
  server.stop();
  serving.join();
}

}  // namespace fmloc::serve
