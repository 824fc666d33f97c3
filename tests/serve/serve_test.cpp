// fmloc serve end to end: the command started on 127.0.0.1 (a free port) with the random-weight
// tiny-a model and a map of the test photographs, every route with good and bad input, stopped by
// SIGTERM (exit 0) whatever happens.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include <fmt/format.h>

#include "fmloc/core.hpp"
#include "fmloc/fmloc.hpp"
#include "serve/request.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
constexpr const char* kToken = "s3cret-token";

// One fmloc serve process; the destructor stops it with SIGTERM (SIGKILL after 20 s).
class ServeProcess {
 public:
  ServeProcess(const fs::path& dir, std::vector<std::string> extra) : err_(dir / "serve.err") {
    std::vector<std::string> args = {"serve", "--map", (dir / "map.fmloc").string(), "--listen", "127.0.0.1:0",
                                     "--token-file", (dir / "token").string(), "--reference", (dir / "ref").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = test::start_cli(args, err_);
    const std::string marker = "listening on http://127.0.0.1:";
    for (int waited_ms = 0; waited_ms < 60'000 && port_ == 0; waited_ms += 20) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      const std::string err = fs::exists(err_) ? read_file(err_) : "";
      if (const std::size_t at = err.find(marker); at != std::string::npos) port_ = std::stoi(err.substr(at + marker.size()));
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) break;
    }
  }
  ~ServeProcess() { stop(); }
  int port() const { return port_; }
  std::string err() const { return read_file(err_); }
  // SIGTERM, then the exit status (128 + signal when it was killed).
  int stop() {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    int status = 0;
    for (int waited_ms = 0; waited_ms < 20'000; waited_ms += 10) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = 0;
        return exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = 0;
    return exit_code_ = 128 + SIGKILL;
  }
  httplib::Client client(bool with_token = true) const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(30);
    if (with_token) c.set_bearer_token_auth(kToken);
    return c;
  }

 private:
  fs::path err_;
  int pid_ = 0, port_ = 0, exit_code_ = -1;
};

// A raw connection: for bodies sent in pieces and for the event stream.
class RawConnection {
 public:
  explicit RawConnection(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) throw std::runtime_error("connect");
    timeval timeout{20, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  }
  ~RawConnection() { ::close(fd_); }
  void send(std::string_view bytes) { ASSERT_EQ(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL), ssize_t(bytes.size())); }
  // Reads until `wanted` appears (or the peer closes or 20 s pass); returns all read so far.
  std::string read_until(std::string_view wanted) {
    char buffer[4096];
    while (received_.find(wanted) == std::string::npos) {
      const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      received_.append(buffer, n);
    }
    return received_;
  }

 private:
  int fd_;
  std::string received_;
};

std::string photo(const std::string& name) { return read_file(test::clip_testdata() / "images" / name); }

class ServeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    const fs::path d = dir_->path();
    test::write_photo_sequences(d);
    test::write_bytes(d / "token", std::string(kToken) + "\n");
    const auto built = test::run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(),
                                      "--sequence", (d / "ref").string(), "--out", (d / "map.fmloc").string()});
    ASSERT_EQ(built.exit_code, 0) << built.err;
    server_ = new ServeProcess(d, {"--workers", "4", "--queue", "2", "--max-subscribers", "2", "--max-body", "1000000",
                                   "--read-timeout", "3", "--max-trajectories", "3"});
    ASSERT_GT(server_->port(), 0) << server_->err();
  }
  static void TearDownTestSuite() {
    if (server_) {
      EXPECT_EQ(server_->stop(), 0) << server_->err();
    }
    delete server_;
    delete dir_;
  }
  static const fs::path& dir() { return dir_->path(); }
  static ServeProcess& server() { return *server_; }

  static json post_frame(httplib::Client& c, const std::string& path, const std::string& image, int want = 200) {
    const auto res = c.Post(path, photo(image), image.ends_with(".png") ? "image/png" : "image/jpeg");
    EXPECT_TRUE(res);
    if (!res) return {};
    EXPECT_EQ(res->status, want) << path << ": " << res->body;
    return json::parse(res->body);
  }
  static std::string new_trajectory(httplib::Client& c, const std::string& body) {
    const auto res = c.Post("/v1/trajectories", body, "application/json");
    EXPECT_TRUE(res && res->status == 201) << (res ? res->body : "no answer");
    return res ? json::parse(res->body).value("id", "") : "";
  }

  static test::TempDir* dir_;
  static ServeProcess* server_;
};
test::TempDir* ServeTest::dir_ = nullptr;
ServeProcess* ServeTest::server_ = nullptr;

// Every error is {"error": "one line"} with the status.
void expect_error(const httplib::Result& res, int status, const std::string& part = "") {
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, status) << res->body;
  const json body = json::parse(res->body, nullptr, false);
  ASSERT_TRUE(body.is_object() && body.contains("error")) << res->body;
  const std::string message = body["error"];
  EXPECT_EQ(message.find('\n'), std::string::npos);
  EXPECT_NE(message.find(part), std::string::npos) << message;
}

TEST_F(ServeTest, HealthNeedsNoTokenAndEverythingElseDoes) {
  auto anonymous = server().client(false);
  const auto health = anonymous.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  expect_error(anonymous.Get("/v1/map"), 401, "token");
  expect_error(anonymous.Post("/v1/localize", photo("pillow_hopper.jpg"), "image/jpeg"), 401);
  anonymous.set_bearer_token_auth("s3cret-tokem");
  expect_error(anonymous.Get("/v1/map"), 401, "wrong token");
  anonymous.set_bearer_token_auth("s3cret-token-and-more");
  expect_error(anonymous.Get("/metrics"), 401, "wrong token");
  auto c = server().client();
  expect_error(c.Get("/v1/nothing"), 404, "no such route");
}

TEST_F(ServeTest, LocalizeAnswersAsTheLocalizer) {
  const Map map = Map::open(dir() / "map.fmloc");
  const Localizer localizer(map);
  auto c = server().client();
  for (const std::string image : {"pillow_hopper_gray.jpg", "derived_crop_235x224.png"}) {
    const json answer = post_frame(c, "/v1/localize", image);
    const Localization local = localizer.localize(ImageInput(test::clip_testdata() / "images" / image));
    EXPECT_EQ(answer["room"], local.room);
    ASSERT_EQ(answer["matches"].size(), local.matches.size());
    for (std::size_t i = 0; i < local.matches.size(); ++i) {
      EXPECT_EQ(answer["matches"][i]["reference"], local.matches[i].reference);
      EXPECT_DOUBLE_EQ(answer["matches"][i]["score"].get<double>(), local.matches[i].score);
      EXPECT_EQ(answer["matches"][i]["pose"]["t"].get<std::vector<double>>(),
                std::vector<double>(local.matches[i].pose->t.begin(), local.matches[i].pose->t.end()));
    }
    ASSERT_EQ(answer["objects"].size(), local.objects.size());
    EXPECT_EQ(answer["objects"][0]["label"], local.objects[0].label);
    EXPECT_TRUE(answer["timings_ms"].contains("localize"));
  }
  const json two = post_frame(c, "/v1/localize?top_n=2&mode=clip-global", "pillow_hopper.jpg");
  EXPECT_EQ(two["matches"].size(), 2u);
}

TEST_F(ServeTest, LocalizeRefusesBadParametersAndBodies) {
  auto c = server().client();
  const std::string jpeg = photo("pillow_hopper.jpg");
  expect_error(c.Post("/v1/localize?model=/etc", jpeg, "image/jpeg"), 400, "unknown parameter model");
  expect_error(c.Post("/v1/localize?top_n=0", jpeg, "image/jpeg"), 400, "top_n");
  expect_error(c.Post("/v1/localize?top_n=two", jpeg, "image/jpeg"), 400, "top_n");
  expect_error(c.Post("/v1/localize?top_n=1&top_n=2", jpeg, "image/jpeg"), 400, "twice");
  expect_error(c.Post("/v1/localize?mode=joint", jpeg, "image/jpeg"), 400, "trajectory");
  expect_error(c.Post("/v1/localize?mode=nearest", jpeg, "image/jpeg"), 400, "mode");
  expect_error(c.Post("/v1/localize", jpeg, "image/gif"), 415, "image/gif");
  expect_error(c.Post("/v1/localize", "", "image/jpeg"), 400, "empty");
  expect_error(c.Post("/v1/localize", jpeg.substr(0, jpeg.size() / 3), "image/jpeg"), 422);
  expect_error(c.Post("/v1/localize", "not an image at all", "image/png"), 422);
  // Over --max-body (1000000 here): refused from the Content-Length, before the body is read.
  RawConnection big(server().port());
  big.send(fmt::format("POST /v1/localize HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nAuthorization: Bearer {}\r\n"
                       "Content-Type: image/jpeg\r\nContent-Length: 1000001\r\n\r\n",
                       server().port(), kToken));
  const std::string answer = big.read_until("}");
  EXPECT_TRUE(answer.starts_with("HTTP/1.1 413")) << answer;
  EXPECT_NE(answer.find("{\"error\":"), std::string::npos) << answer;
}

TEST_F(ServeTest, TrajectoryFramesAreOnlineFilteredAndIdempotentBySeq) {
  auto c = server().client();
  const std::string id = new_trajectory(c, R"({"filter": "hmm"})");
  ASSERT_FALSE(id.empty());
  const test::CommandResult localized =
      test::run_cli({"localize", "--map", (dir() / "map.fmloc").string(), "--sequence", (dir() / "query").string(),
                     "--out", (dir() / "online.csv").string(), "--filter", "hmm", "--online"});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  const Sequence queries = read_sequence(dir() / "query");
  std::vector<ResultRow> rows;
  for (std::size_t q = 0; q < queries.frames.size(); ++q) {
    const std::string path = fmt::format("/v1/trajectories/{}/frames?seq={}", id, q);
    const auto res = c.Post(path, read_file(queries.frames[q].image), "image/jpeg");
    ASSERT_TRUE(res && res->status == 200) << (res ? res->body : "");
    if (q == 1) {  // a retry: the stored answer, and the frame is not fed again
      const auto again = c.Post(path, read_file(queries.frames[q].image), "image/jpeg");
      ASSERT_TRUE(again);
      EXPECT_EQ(again->body, res->body);
    }
    const json a = json::parse(res->body);
    EXPECT_EQ(a["frame"], q);
    Localization l{.room = a["room"]};
    for (const json& o : a["objects"]) l.objects.push_back({o["label"], o["score"]});
    for (const json& m : a["matches"]) {
      const auto t = m["pose"]["t"].get<std::array<double, 3>>();
      const auto r = m["pose"]["q"].get<std::array<double, 4>>();
      l.matches.push_back({m["reference"], Pose{t, r}, m["score"], m["s_obj"], m["s_room"]});
    }
    for (ResultRow& row : result_rows(queries.frames[q].name, l)) rows.push_back(std::move(row));
  }
  write_results_csv(dir() / "served.csv", rows);
  EXPECT_EQ(read_file(dir() / "served.csv"), read_file(dir() / "online.csv"));

  const auto got = c.Get("/v1/trajectories/" + id);
  ASSERT_TRUE(got && got->status == 200);
  EXPECT_EQ(json::parse(got->body)["frames"].size(), queries.frames.size());
  EXPECT_EQ(json::parse(got->body)["filter"], "hmm");
  const auto deleted = c.Delete("/v1/trajectories/" + id);
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 204);
  expect_error(c.Get("/v1/trajectories/" + id), 404, id);
  expect_error(c.Delete("/v1/trajectories/" + id), 404);
  expect_error(c.Post("/v1/trajectories/" + id + "/frames", photo("vpr_q1.jpg"), "image/jpeg"), 404);
}

TEST_F(ServeTest, TrajectoryRequestsRefuseBadInput) {
  auto c = server().client();
  expect_error(c.Post("/v1/trajectories", "{", "application/json"), 400, "not JSON");
  expect_error(c.Post("/v1/trajectories", "[1]", "application/json"), 400, "object");
  expect_error(c.Post("/v1/trajectories", R"({"filter": "kalman"})", "application/json"), 400, "filter");
  expect_error(c.Post("/v1/trajectories", R"({"filter_motion_m": -1})", "application/json"), 400, "filter_motion_m");
  expect_error(c.Post("/v1/trajectories", R"({"model": "/tmp/x"})", "application/json"), 400, "unknown field model");
  expect_error(c.Post("/v1/trajectories", R"({"mode": 3})", "application/json"), 400, "mode");
  const std::string id = new_trajectory(c, R"({"mode": "joint", "filter": "none"})");
  expect_error(c.Post("/v1/trajectories/" + id + "/frames?seq=-1", photo("vpr_q1.jpg"), "image/jpeg"), 400, "seq");
  expect_error(c.Post("/v1/trajectories/" + id + "/frames?top_n=1", photo("vpr_q1.jpg"), "image/jpeg"), 400, "top_n");
  expect_error(c.Post("/v1/trajectories/" + id + "/frames", "garbage", "image/jpeg"), 422);
  post_frame(c, "/v1/trajectories/" + id + "/frames", "vpr_q1.jpg");
  // The cap (3 here): the 4th at once is refused with 503 until one ends.
  std::vector<std::string> ids = {id};
  for (int i = 0; i < 2; ++i) ids.push_back(new_trajectory(c, ""));
  const auto refused = c.Post("/v1/trajectories", "", "application/json");
  expect_error(refused, 503, "trajectories");
  EXPECT_EQ(refused->get_header_value("Retry-After"), "1");
  for (const std::string& i : ids) c.Delete("/v1/trajectories/" + i);
}

TEST_F(ServeTest, MapThumbnailsAndDescription) {
  auto c = server().client();
  const auto map = c.Get("/v1/map");
  ASSERT_TRUE(map && map->status == 200);
  const json m = json::parse(map->body);
  EXPECT_EQ(m["frames"].size(), 5u);
  EXPECT_EQ(m["rooms"], json({"kitchen", "office"}));
  EXPECT_EQ(m["extent"]["min"].size(), 3u);
  const std::string first = m["frames"][0]["name"];
  const auto thumbnail = c.Get("/v1/frames/" + first + "/thumbnail");
  ASSERT_TRUE(thumbnail && thumbnail->status == 200) << (thumbnail ? thumbnail->body : "");
  EXPECT_EQ(thumbnail->get_header_value("Content-Type"), "image/jpeg");
  EXPECT_EQ(thumbnail->body.substr(0, 3), "\xFF\xD8\xFF");
  expect_error(c.Get("/v1/frames/nothing.jpg/thumbnail"), 404, "nothing.jpg");
  expect_error(c.Get("/v1/frames/%2E%2E%2Ftoken/thumbnail"), 404, "../token");
  expect_error(c.Get("/v1/frames/bad%zz/thumbnail"), 400, "escape");

  const auto openapi = c.Get("/v1/openapi.json");
  ASSERT_TRUE(openapi && openapi->status == 200);
  const json api = json::parse(openapi->body);
  for (const char* path : {"/healthz", "/v1/localize", "/v1/trajectories", "/v1/trajectories/{id}",
                           "/v1/trajectories/{id}/frames", "/v1/map", "/v1/search", "/v1/frames/{name}/thumbnail", "/v1/events",
                           "/metrics"})
    EXPECT_TRUE(api["paths"].contains(path)) << path;
}

TEST_F(ServeTest, SearchRanksAsTheLocalizer) {
  const Localizer localizer(Map::open(dir() / "map.fmloc"));
  auto c = server().client();
  const auto expected = [&](const std::string& text, SearchOptions options) {
    return json::parse(search_json(localizer.search(std::span(&text, 1), options)))[0];
  };
  const auto answer = [&](const std::string& query) {
    const auto res = c.Get("/v1/search?" + query);
    EXPECT_TRUE(res && res->status == 200) << query << ": " << (res ? res->body : "no answer");
    EXPECT_EQ(res ? res->get_header_value("Content-Type") : "", "application/json");
    return res ? json::parse(res->body) : json();
  };
  const json rooms = answer("q=a%20coffee%20machine&by=room&top=2");
  EXPECT_EQ(rooms, expected("a coffee machine", {.top = 2, .by = SearchBy::Room}));
  EXPECT_EQ(rooms["rooms"].size(), 2u);  // the map's two rooms, each with its best frames
  EXPECT_FALSE(rooms["rooms"][0]["frames"].empty());
  const json frames = answer("q=pillow&top=3");
  EXPECT_EQ(frames, expected("pillow", {.top = 3}));
  EXPECT_EQ(frames["by"], "frame");
  EXPECT_EQ(frames["frames"].size(), 3u);
  EXPECT_EQ(answer("q=sofa&by=room&room_frames=1&label_scores=fused"),
            expected("sofa", {.by = SearchBy::Room, .room_frames = 1, .label_scores = SearchLabelScores::Fused}));
  // Text that is not UTF-8 is searched as it is and answered as JSON (U+FFFD in its place).
  EXPECT_EQ(answer("q=caf%E9")["text"], "caf\uFFFD");
}

TEST_F(ServeTest, SearchRefusesBadParameters) {
  auto c = server().client();
  expect_error(c.Get("/v1/search"), 400, "parameter q is missing");
  expect_error(c.Get("/v1/search?by=room"), 400, "parameter q is missing");
  expect_error(c.Get("/v1/search?q="), 400, "parameter q: empty");
  expect_error(c.Get("/v1/search?q=%20%20"), 400, "parameter q: empty");
  expect_error(c.Get("/v1/search?q=a%0Ab"), 400, "control character");
  expect_error(c.Get("/v1/search?q=" + std::string(serve::kMaxSearchText + 1, 'x')), 400, "at most 1000 bytes");
  expect_error(c.Get("/v1/search?q=sink&q=sofa"), 400, "twice");
  expect_error(c.Get("/v1/search?q=sink&by=floor"), 400, "by");
  expect_error(c.Get("/v1/search?q=sink&top=0"), 400, "top");
  expect_error(c.Get("/v1/search?q=sink&top=3x"), 400, "top");
  expect_error(c.Get("/v1/search?q=sink&prompt=%7B%7D"), 400, "unknown parameter prompt");
  expect_error(c.Get("/v1/search?q=sink&model=/etc"), 400, "unknown parameter model");
  expect_error(server().client(false).Get("/v1/search?q=sink"), 401, "token");
}

TEST_F(ServeTest, ThumbnailsOnlyInsideTheReferenceFolder) {
  // A second server whose --reference is another folder: the map's images are outside it.
  test::TempDir other;
  fs::copy(dir() / "map.fmloc", other / "map.fmloc");
  fs::copy(dir() / "token", other / "token");
  fs::create_directories(other / "ref");
  ServeProcess elsewhere(other.path(), {});
  ASSERT_GT(elsewhere.port(), 0) << elsewhere.err();
  auto c = elsewhere.client();
  const json m = json::parse(c.Get("/v1/map")->body);
  expect_error(c.Get("/v1/frames/" + m["frames"][0]["name"].get<std::string>() + "/thumbnail"), 404,
               "not inside");
  EXPECT_EQ(elsewhere.stop(), 0) << elsewhere.err();
}

TEST_F(ServeTest, IdleTrajectoriesExpire) {
  test::TempDir own;
  for (const char* f : {"map.fmloc", "token"}) fs::copy(dir() / f, own / f);
  fs::create_directories(own / "ref");
  ServeProcess process(own.path(), {"--trajectory-idle-s", "1"});
  ASSERT_GT(process.port(), 0) << process.err();
  auto c = process.client();
  const std::string idle = new_trajectory(c, ""), busy = new_trajectory(c, "");
  for (int i = 0; i < 5; ++i) {  // busy gets a frame every 0.5 s, idle none
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    post_frame(c, "/v1/trajectories/" + busy + "/frames", "vpr_q1.jpg");
  }
  expect_error(c.Get("/v1/trajectories/" + idle), 404, idle);
  const auto kept = c.Get("/v1/trajectories/" + busy);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->status, 200);
  EXPECT_EQ(process.stop(), 0) << process.err();
}

TEST_F(ServeTest, MetricsCountRequestsByRouteAndStatus) {
  auto c = server().client();
  post_frame(c, "/v1/localize", "vpr_q1.jpg");
  expect_error(c.Post("/v1/localize", "x", "image/bmp"), 415);
  const auto metrics = c.Get("/metrics");
  ASSERT_TRUE(metrics && metrics->status == 200);
  const std::string& text = metrics->body;
  for (const char* line : {"fmloc_requests_total{method=\"POST\",route=\"/v1/localize\",status=\"200\"}",
                           "fmloc_requests_total{method=\"POST\",route=\"/v1/localize\",status=\"415\"}",
                           "fmloc_request_duration_seconds_bucket{le=\"+Inf\"}", "fmloc_queue_depth ",
                           "fmloc_model_loaded{model=\""})
    EXPECT_NE(text.find(line), std::string::npos) << line << "\n" << text;
}

TEST_F(ServeTest, CookieFromTheTokenOnlyForThisOrigin) {
  auto anonymous = server().client(false);
  expect_error(anonymous.Get("/?token=wrong"), 401, "wrong token");
  const auto login = anonymous.Get("/?token=" + std::string(kToken));
  ASSERT_TRUE(login);
  EXPECT_EQ(login->status, 303);
  const std::string cookie = login->get_header_value("Set-Cookie");
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
  const std::string pair = cookie.substr(0, cookie.find(';'));
  const auto page = anonymous.Get("/", {{"Cookie", pair}});
  ASSERT_TRUE(page && page->status == 200);
  EXPECT_NE(page->body.find("<svg id=\"plan\""), std::string::npos);
  EXPECT_EQ(page->body.find("http://"), page->body.find("http://www.w3.org/2000/svg"));  // nothing from elsewhere
  const auto with_cookie = anonymous.Get("/v1/map", {{"Cookie", pair}});
  ASSERT_TRUE(with_cookie);
  EXPECT_EQ(with_cookie->status, 200);
  expect_error(anonymous.Get("/v1/map", {{"Cookie", pair}, {"Origin", "http://evil.example"}}), 403, "Origin");
  expect_error(anonymous.Get("/v1/map", {{"Cookie", pair}, {"Host", "rebound.example:80"}}), 403, "Host");
  expect_error(anonymous.Get("/v1/map", {{"Cookie", "fmloc_token=guess"}}), 401, "wrong token");
}

TEST_F(ServeTest, EventsStreamEveryLocalizationAndAreCapped) {
  RawConnection stream(server().port());
  stream.send(fmt::format("GET /v1/events HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nAuthorization: Bearer {}\r\n\r\n",
                          server().port(), kToken));
  EXPECT_NE(stream.read_until("\r\n\r\n").find("text/event-stream"), std::string::npos);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto c = server().client();
  const std::string id = new_trajectory(c, R"({"filter": "hmm"})");
  const json answer = post_frame(c, "/v1/trajectories/" + id + "/frames", "pillow_flower.jpg");
  const std::string received = stream.read_until("\"trajectory\":\"" + id + "\"");
  EXPECT_NE(received.find("data: {"), std::string::npos) << received;
  EXPECT_NE(received.find("\"room\":" + answer["room"].dump()), std::string::npos) << received;
  const auto thumbnail = c.Get("/v1/trajectories/" + id + "/thumbnail");
  ASSERT_TRUE(thumbnail);
  EXPECT_EQ(thumbnail->status, 200);
  RawConnection second(server().port());
  second.send(fmt::format("GET /v1/events HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nAuthorization: Bearer {}\r\n\r\n",
                          server().port(), kToken));
  second.read_until("\r\n\r\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  expect_error(c.Get("/v1/events"), 503, "viewers");
  c.Delete("/v1/trajectories/" + id);
}

TEST_F(ServeTest, FullQueueAnswers503AndRecovers) {
  // A server of its own, so that no connection or event stream of another test holds a worker.
  test::TempDir own;
  for (const char* f : {"map.fmloc", "token"}) fs::copy(dir() / f, own / f);
  fs::create_directories(own / "ref");
  ServeProcess process(own.path(), {"--workers", "2", "--queue", "1", "--max-subscribers", "1", "--read-timeout", "20"});
  ASSERT_GT(process.port(), 0) << process.err();
  auto c = process.client();
  // 2 workers and 1 waiting connection, each held by a body that never comes (read timeout 20 s,
  // longer than a loaded machine may take to get to the request below).
  std::vector<std::unique_ptr<RawConnection>> holders;
  for (int i = 0; i < 3; ++i) {
    holders.push_back(std::make_unique<RawConnection>(process.port()));
    holders.back()->send(fmt::format("POST /v1/localize HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nAuthorization: Bearer {}\r\n"
                                     "Content-Type: image/jpeg\r\nContent-Length: 1000\r\n\r\nxx",
                                     process.port(), kToken));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto refused = c.Get("/v1/map");
  expect_error(refused, 503, "busy");
  EXPECT_EQ(refused->get_header_value("Retry-After"), "1");
  holders.clear();
  bool recovered = false;
  for (int i = 0; i < 100 && !recovered; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto res = c.Get("/v1/map");
    recovered = res && res->status == 200;
  }
  EXPECT_TRUE(recovered);
}

TEST_F(ServeTest, SigtermFinishesTheRequestInFlightAndExitsZero) {
  test::TempDir own;
  for (const char* f : {"map.fmloc", "token"}) fs::copy(dir() / f, own / f);
  fs::create_directories(own / "ref");
  ServeProcess process(own.path(), {});
  ASSERT_GT(process.port(), 0) << process.err();
  const std::string jpeg = photo("pillow_hopper.jpg");
  RawConnection request(process.port());
  request.send(fmt::format("POST /v1/localize HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nAuthorization: Bearer {}\r\n"
                           "Content-Type: image/jpeg\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                           process.port(), kToken, jpeg.size()));
  request.send(std::string_view(jpeg).substr(0, jpeg.size() / 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::thread terminate([&] { EXPECT_EQ(process.stop(), 0) << process.err(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  request.send(std::string_view(jpeg).substr(jpeg.size() / 2));
  const std::string answer = request.read_until("}");
  terminate.join();
  EXPECT_TRUE(answer.starts_with("HTTP/1.1 200")) << answer;
  EXPECT_NE(answer.find("\"room\""), std::string::npos) << answer;
  EXPECT_NE(process.err().find("SIGTERM, stopping"), std::string::npos) << process.err();
}

TEST(ServeRequest, ParametersFromTheAllowListOnly) {
  const LocalizerOptions o = serve::with_parameters({}, {{"top_n", "3"}, {"min_score", "0.5"}, {"landmark_rule", "restrict"}});
  EXPECT_EQ(o.top_n, 3);
  EXPECT_EQ(o.min_score, 0.5);
  EXPECT_EQ(o.landmark_rule, LandmarkRule::Restrict);
  EXPECT_EQ(test::error_of([] { serve::with_parameters({}, {{"engine.threads", "1"}}); }).find("unknown parameter"), 0u);
  EXPECT_NE(test::error_of([] { serve::with_parameters({}, {{"theta", "nan"}}); }), "(no error)");
  EXPECT_NE(test::error_of([] { serve::with_parameters({}, {{"top_n", " 3"}}); }), "(no error)");
  EXPECT_EQ(serve::percent_decode("a%20b%2Fc"), "a b/c");
  EXPECT_EQ(serve::percent_decode("a%2"), std::nullopt);
  EXPECT_EQ(serve::percent_decode("%00"), std::nullopt);
  EXPECT_EQ(serve::parse_seq("42"), 42u);
  EXPECT_NE(test::error_of([] { serve::parse_seq("+1"); }), "(no error)");
  EXPECT_NE(test::error_of([] { serve::parse_seq("1234567890123456789"); }), "(no error)");
  const serve::SearchRequest search =
      serve::parse_search_request({{"by", "room"}, {"q", "the coffee machine"}, {"top", "2"}, {"room_frames", "4"}});
  EXPECT_EQ(search.text, "the coffee machine");
  EXPECT_EQ(search.options.by, SearchBy::Room);
  EXPECT_EQ(search.options.top, 2);
  EXPECT_EQ(search.options.room_frames, 4);
  EXPECT_FALSE(search.options.prompt);
  EXPECT_EQ(test::error_of([] { serve::parse_search_request({{"q", "x"}, {"prompt", "{}"}}); }).find("unknown parameter"), 0u);
  EXPECT_EQ(serve::search_text(" sink "), " sink ");
  EXPECT_NE(test::error_of([] { serve::search_text("a\tb"); }).find("control character"), std::string::npos);
  const serve::TrajectoryRequest r = serve::parse_trajectory_request(
      R"({"filter": "hmm-smooth", "filter_motion_m": null, "filter_temperature": 2, "mode": "local"})", MatchMode::Semantic);
  EXPECT_EQ(r.options.filter, SequenceFilter::HmmSmooth);
  EXPECT_FALSE(r.options.filter_motion_m);
  EXPECT_EQ(r.options.filter_temperature, 2.0);
  EXPECT_EQ(r.mode, MatchMode::Local);
  EXPECT_NE(test::error_of([] { serve::parse_trajectory_request(R"({"filter": null})", MatchMode::Semantic); })
                .find("must not be null"),
            std::string::npos);
}

TEST(ServeRefusals, NonLoopbackWithoutTokenAndBadOptions) {
  test::TempDir d;
  const auto refused = test::run_cli({"serve", "--map", (d / "none.fmloc").string(), "--listen", "0.0.0.0:0"});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("beyond loopback"), std::string::npos) << refused.err;
  const auto workers = test::run_cli({"serve", "--map", (d / "none.fmloc").string(), "--workers", "2", "--max-subscribers", "2"});
  EXPECT_EQ(workers.exit_code, 1);
  EXPECT_NE(workers.err.find("below"), std::string::npos) << workers.err;
}

}  // namespace
}  // namespace fmloc
