#include "fmloc/hub.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <string_view>

#include "fmloc/core.hpp"
#include "hub/hub_names.hpp"
#include "io/atomic_files.hpp"
#include "io/http.hpp"
#include "io/sha256.hpp"

namespace fmloc {

namespace fs = std::filesystem;

const std::vector<std::string> kHubModelFiles = {
    "config.json", "model.safetensors", "preprocessor_config.json", "vocab.json", "merges.txt",
    "tokenizer_config.json", "special_tokens_map.json", "open_clip_config.json", "open_clip_model.safetensors"};

namespace {

using namespace hub;

constexpr int kMaxRedirects = 10;
constexpr std::size_t kWriteBuffer = 1 << 20;

std::string env(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

// The size header `name` announces; nullopt when absent, an error naming the URL when it is not a
// number that fits 64 bits.
std::optional<std::uint64_t> size_header(const HttpResponse& res, const char* name, const std::string& url) {
  if (!res.has_header(name)) return std::nullopt;
  const std::string text = res.header(name);
  if (const auto size = parse_u64(text)) return size;
  throw Error(fmt::format("{}: the server sent an invalid {} '{}'", url, name, short_printable(text)));
}

// Up to 4 kB of a small file, "" when it cannot be read; never through a symlink.
std::string read_small_file(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return "";
  char buffer[4096];
  ssize_t n;
  do n = ::read(fd, buffer, sizeof buffer);
  while (n < 0 && errno == EINTR);
  ::close(fd);
  return n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : "";
}

bool is_redirect(int status) {
  return status == 301 || status == 302 || status == 303 || status == 307 || status == 308;
}

// The origins a pull talks to, one keep-alive connection each. The token goes to the hub's own
// origin only, never to the CDN its redirects point to. No deadline: a 1.7 GB checkpoint takes
// its time; a server that sends nothing for PullOptions::stall_timeout_s (60 s) fails the
// download, which the next run resumes.
class Http {
 public:
  Http(std::string hub_origin, std::string token, double stall_timeout_s)
      : session_({.connect_timeout_s = 15, .stall_timeout_s = stall_timeout_s, .decompress = false, .keep_alive = true}),
        hub_origin_(std::move(hub_origin)),
        token_(std::move(token)) {}

  HttpResult send(const char* method, const Url& url, std::uint64_t range_start,
                  const HttpHeadersCallback& on_headers = {}, const HttpBodyCallback& on_body = {}) {
    // identity: Content-Length and the bytes are the file's own, not a compressed form.
    HttpRequest request{.method = method, .url = url, .headers = {{"Accept-Encoding", "identity"}, {"User-Agent", "fmloc"}}};
    if (!token_.empty() && url.origin() == hub_origin_) request.headers.emplace_back("Authorization", "Bearer " + token_);
    if (range_start > 0) request.headers.emplace_back("Range", fmt::format("bytes={}-", range_start));
    return session_.send(request, on_headers, on_body);
  }

  bool has_token() const { return !token_.empty(); }

 private:
  HttpSession session_;
  std::string hub_origin_, token_;
};

// A FILE.incomplete download, locked against a second pull writing it at the same time.
//
// `key` (local_dir only) names where the bytes come from (ETag and commit); it is kept in
// FILE.incomplete.meta, and bytes left under another key, or none, are dropped: FILE.incomplete in
// a folder could be from any revision, and splicing two files of the same size would go unnoticed
// for a file without a checksum. In the cache the name is the ETag, so no key is needed.
class PartialFile {
 public:
  PartialFile(fs::path path, std::optional<std::string> key) : path_(std::move(path)) {
    // O_NOFOLLOW: a symlink planted at FILE.incomplete must not make the download write (and
    // truncate) the file it points to. O_NONBLOCK: a planted FIFO must not block the open.
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC, 0644);
    if (fd_ < 0 && errno == ELOOP)
      throw Error(fmt::format("{}: is a symbolic link; refusing to download through it (remove it and run the command again)",
                              path_.string()));
    if (fd_ < 0) throw Error(fmt::format("{}: cannot create: {}", path_.string(), std::strerror(errno)));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw Error(fmt::format("{}: another fmloc models pull is downloading this file", path_.string()));
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode) || st.st_nlink != 1) {
      ::close(fd_);
      throw Error(fmt::format("{}: not a plain file of its own (a hard link or a special file); refusing to "
                              "download into it (remove it and run the command again)",
                              path_.string()));
    }
    if (key) {
      meta_ = path_;
      meta_ += ".meta";
      try {
        if (key->empty() || read_small_file(meta_) != *key) {
          keep(0);  // first: the new key must never describe old bytes
          if (key->empty())
            fs::remove(meta_);
          else
            write_file_atomic(meta_, *key);
        }
      } catch (...) {
        ::close(fd_);
        throw;
      }
    }
  }
  ~PartialFile() {
    if (fd_ < 0) return;
    try {
      flush();
      if (size() == 0) remove();  // nothing to resume: leave no empty file behind
    } catch (const Error&) {
    }
    if (fd_ >= 0) ::close(fd_);
  }
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;

  const fs::path& path() const { return path_; }
  std::uint64_t size() const {
    struct stat st {};
    if (::fstat(fd_, &st) != 0) throw Error(fmt::format("{}: cannot stat: {}", path_.string(), std::strerror(errno)));
    return static_cast<std::uint64_t>(st.st_size);
  }
  // Keeps the first `offset` bytes; what follows is written after them.
  void keep(std::uint64_t offset) {
    buffer_.clear();
    if (::ftruncate(fd_, static_cast<off_t>(offset)) != 0 || ::lseek(fd_, static_cast<off_t>(offset), SEEK_SET) < 0)
      throw Error(fmt::format("{}: cannot truncate: {}", path_.string(), std::strerror(errno)));
  }
  void append(const char* data, std::size_t n) {
    buffer_.append(data, n);
    if (buffer_.size() >= kWriteBuffer) flush();
  }
  void flush() {
    try {
      write_all(fd_, buffer_, path_);
    } catch (...) {
      buffer_.clear();  // a second flush must not write again what may be half written
      throw;
    }
    buffer_.clear();
  }
  void sync() {
    flush();
    if (::fsync(fd_) != 0) throw Error(fmt::format("{}: write failed: {}", path_.string(), std::strerror(errno)));
  }
  // Drops the download (and its key).
  void remove() {
    buffer_.clear();
    ::unlink(path_.c_str());
    if (!meta_.empty()) ::unlink(meta_.c_str());
    ::close(fd_);
    fd_ = -1;
  }
  // Syncs the bytes and renames them into place as `target`, durably.
  void finish(const fs::path& target) {
    sync();
    if (::rename(path_.c_str(), target.c_str()) != 0)
      throw Error(fmt::format("{}: cannot rename into place: {}", target.string(), std::strerror(errno)));
    if (!meta_.empty()) ::unlink(meta_.c_str());
    ::close(fd_);
    fd_ = -1;
    sync_folder(target.parent_path());
  }

 private:
  fs::path path_, meta_;
  int fd_ = -1;
  std::string buffer_;
};

// What the hub says about one file.
struct RemoteFile {
  std::string name;
  bool exists = false;
  std::string resolve_url;  // where the download starts (the hub redirects to its CDN afresh) and messages name
  std::string etag;         // X-Linked-Etag (LFS: the sha256), else ETag (the git blob sha)
  std::string sha256;       // verified when the hub gave it
  std::string git_sha1;     // the ETag when it is a git blob SHA-1 and there is no sha256: verified
  std::optional<std::uint64_t> size;
  std::string commit;  // X-Repo-Commit
};

class Puller {
 public:
  Puller(std::string repo_id, const PullOptions& options, std::string endpoint, std::string token)
      : repo_(std::move(repo_id)),
        options_(options),
        endpoint_(std::move(endpoint)),
        hub_origin_(parse_url(endpoint_).origin()),
        http_(hub_origin_, std::move(token), options.stall_timeout_s) {}

  RemoteFile resolve(const std::string& file, const std::string& revision);
  PulledFileState fetch(const RemoteFile& f, const fs::path& target);

 private:
  void download(const RemoteFile& f, PartialFile& out, std::uint64_t offset);
  // false: the caller asked to stop.
  bool report(const RemoteFile& f, std::uint64_t done, std::uint64_t resumed_from,
              std::chrono::steady_clock::time_point start, bool finished) const;
  // from_hub: the hub answered (not its CDN), so 401 and 403 are about the token.
  Error http_error(const std::string& url, const HttpResponse& res, bool from_hub = true) const;

  std::string repo_;
  const PullOptions& options_;
  std::string endpoint_, hub_origin_;
  Http http_;
};

Error unreachable(const std::string& url, const HttpResult& result) {
  return Error(fmt::format("cannot reach {}: {} (check the network and HF_ENDPOINT)", url, result.failure_text));
}

Error Puller::http_error(const std::string& url, const HttpResponse& res, bool from_hub) const {
  const std::string hub_says = res.has_header("X-Error-Message") ? " (" + res.header("X-Error-Message") + ")" : "";
  const std::string head = fmt::format("{}: HTTP {}{}", url, res.status, hub_says);
  if (!from_hub) return Error(fmt::format("{} {}", head, res.reason));
  if (res.status == 401 && http_.has_token())
    return Error(fmt::format("{}: HF_TOKEN was not accepted for repository {}; check the token and the repository id",
                             head, repo_));
  if (res.status == 401)
    return Error(fmt::format(
        "{}: repository {} does not exist, or is private or gated: set HF_TOKEN to a token with access", head, repo_));
  if (res.status == 403)
    return Error(
        fmt::format("{}: the token has no access to repository {} (for a gated repository, accept its "
                    "conditions on its hub page first)",
                    head, repo_));
  return Error(fmt::format("{} {}", head, res.reason));
}

RemoteFile Puller::resolve(const std::string& file, const std::string& revision) {
  RemoteFile f;
  f.name = file;
  f.resolve_url = fmt::format("{}/{}/resolve/{}/{}", endpoint_, repo_, percent_encode(revision), percent_encode(file));
  Url u = parse_url(f.resolve_url);
  for (int hop = 0; hop <= kMaxRedirects; ++hop) {
    const HttpResult r = http_.send("HEAD", u, 0);
    if (!r.ok()) throw unreachable(f.resolve_url, r);
    const HttpResponse& res = *r.response;
    if (f.commit.empty()) f.commit = res.header("X-Repo-Commit");
    if (f.etag.empty() && res.has_header("X-Linked-Etag")) {
      f.etag = unquote_etag(res.header("X-Linked-Etag"));
      if (is_hex(f.etag, 64)) f.sha256 = lower(f.etag);
    }
    if (!f.size) f.size = size_header(res, "X-Linked-Size", f.resolve_url);
    if (res.status == 200) {
      f.exists = true;
      if (f.etag.empty()) f.etag = unquote_etag(res.header("ETag"));
      if (!f.size) f.size = size_header(res, "Content-Length", f.resolve_url);
      // The ETag of a file kept in git (not LFS) is its git blob SHA-1: a checksum, for free.
      if (f.sha256.empty() && is_hex(f.etag, 40)) f.git_sha1 = lower(f.etag);
      return f;
    }
    if (is_redirect(res.status)) {
      if (!res.has_header("Location"))
        throw Error(fmt::format("{}: HTTP {} redirect without a Location", f.resolve_url, res.status));
      // The hub redirects an LFS file to its CDN with the file's sha256 and size; other
      // redirects (a renamed repository) lead to the hub again.
      if (res.has_header("X-Linked-Etag")) {
        f.exists = true;
        return f;
      }
      u = resolve_location(u, res.header("Location"));
      continue;
    }
    if (res.status == 404) return f;
    throw http_error(f.resolve_url, res);
  }
  throw Error(fmt::format("{}: more than {} redirects", f.resolve_url, kMaxRedirects));
}

bool Puller::report(const RemoteFile& f, std::uint64_t done, std::uint64_t resumed_from,
                    std::chrono::steady_clock::time_point start, bool finished) const {
  if (!options_.progress) return true;
  DownloadProgress p;
  p.file = f.name;
  p.bytes_done = done;
  p.bytes_total = f.size.value_or(0);
  p.resumed_from = resumed_from;
  p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  p.finished = finished;
  return options_.progress(p);
}

// Appends the bytes after `offset` to `out` (Range request), or rewrites it when the server
// answers with the whole file.
void Puller::download(const RemoteFile& f, PartialFile& out, std::uint64_t offset) {
  const auto start = std::chrono::steady_clock::now();
  // From the hub again rather than the CDN URL the metadata saw: signed CDN URLs expire while
  // earlier files download.
  Url u = parse_url(f.resolve_url);
  bool restarted = false;
  for (int hop = 0; hop <= kMaxRedirects; ++hop) {
    // CDN URLs are signed: messages name the hub's URL and the CDN's origin only.
    const bool from_hub = u.origin() == hub_origin_;
    const std::string where = from_hub ? f.resolve_url : f.resolve_url + " (via " + u.origin() + ")";
    bool accepted = false;  // a 200 or a 206 for the range asked for: the body is the file's
    std::uint64_t done = offset, resumed_from = offset;
    // The file's announced size (the hub's, else this answer's Content-Length): reading stops at
    // the first byte past it, so a server streaming on cannot fill the disk. Without one, at the
    // first byte past kMaxSmallFileBytes: what the hub sends without a size (no LFS file) are the
    // small files of a model folder, and fmloc reads none bigger.
    std::optional<std::uint64_t> total = f.size;
    bool too_long = false, unannounced_too_long = false;
    std::exception_ptr failure;
    bool stopped = false;
    const HttpResult r = http_.send(
        "GET", u, offset,
        [&](const HttpResponse& res) {
          try {
            if (res.status == 200) {  // the whole file: start over
              out.keep(0);
              done = resumed_from = 0;
              accepted = true;
            } else if (res.status == 206 && offset > 0 && range_start(res.header("Content-Range")) == offset) {
              out.keep(offset);
              accepted = true;
            }
            if (accepted) {
              if (const auto length = size_header(res, "Content-Length", where)) {
                if (!total && *length <= std::numeric_limits<std::uint64_t>::max() - done) total = done + *length;
                too_long = total && *length > *total - done;
              }
            }
          } catch (...) {
            failure = std::current_exception();
            return false;
          }
          return accepted && !too_long;
        },
        [&](const char* data, std::size_t n) {
          if (total && n > *total - done) {
            too_long = true;
            return false;
          }
          if (!total && n > kMaxSmallFileBytes - std::min(done, kMaxSmallFileBytes)) {
            unannounced_too_long = true;
            return false;
          }
          try {
            out.append(data, n);
          } catch (...) {
            failure = std::current_exception();
            return false;
          }
          done += n;
          stopped = !report(f, done, resumed_from, start, false);
          return !stopped;
        });
    if (too_long) {
      out.remove();
      throw Error(fmt::format("{}: the server sends more than the {} bytes announced for the file; stopped and "
                              "removed the download",
                              where, *total));
    }
    if (unannounced_too_long) {
      out.remove();
      throw Error(fmt::format("{}: {} has no announced size and the server sends more than {} MiB, the most fmloc "
                              "downloads of a file without one; stopped and removed the download",
                              where, f.name, kMaxSmallFileBytes >> 20));
    }
    out.flush();  // what arrived stays for the next run to resume
    if (failure) std::rethrow_exception(failure);
    if (stopped)
      throw Cancelled(fmt::format("{}: download stopped after {} bytes; run the command again to resume",
                                  f.resolve_url, done));
    if (accepted) {
      if (!r.ok()) {
        const std::string of = total ? fmt::format(" of {}", *total) : "";
        throw Error(fmt::format("{}: download interrupted after {}{} bytes ({}); run the command again to resume",
                                where, done, of, r.failure_text));
      }
      report(f, done, resumed_from, start, true);
      return;
    }
    if (!r.response) throw unreachable(where, r);
    const HttpResponse& res = *r.response;
    if (is_redirect(res.status) && res.has_header("Location")) {
      u = resolve_location(u, res.header("Location"));
      continue;
    }
    // 416 or a 206 for another range: the kept bytes do not fit the file, so fetch it whole.
    if ((res.status == 416 || res.status == 206) && offset > 0 && !restarted) {
      out.keep(0);
      offset = 0;
      restarted = true;
      continue;
    }
    throw http_error(where, res, from_hub);
  }
  throw Error(fmt::format("{}: more than {} redirects", f.resolve_url, kMaxRedirects));
}

// Whether `path` holds the file the hub describes (by size, and checksum when known).
bool is_complete(const RemoteFile& f, const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  if (f.size && fs::file_size(path) != *f.size) return false;
  if (!f.sha256.empty()) return sha256_file_hex(path) == f.sha256;
  if (!f.git_sha1.empty()) return git_blob_sha1_file_hex(path) == f.git_sha1;
  return true;
}

// Checks the download against the checksum the hub gave; a mismatch removes it.
void verify(const RemoteFile& f, PartialFile& out) {
  std::string kind, expected, actual;
  if (!f.sha256.empty()) {
    kind = "sha256";
    expected = f.sha256;
    actual = sha256_file_hex(out.path());
  } else if (!f.git_sha1.empty()) {
    kind = "git blob sha1";
    expected = f.git_sha1;
    actual = git_blob_sha1_file_hex(out.path());
  }
  if (actual == expected) return;
  out.remove();
  throw Error(fmt::format("{}: {} mismatch: expected {}, got {}; removed the corrupted download, run the command again",
                          f.resolve_url, kind, expected, actual));
}

PulledFileState Puller::fetch(const RemoteFile& f, const fs::path& target) {
  if (is_complete(f, target)) return PulledFileState::AlreadyComplete;
  fs::create_directories(target.parent_path());
  fs::path partial = target;
  partial += ".incomplete";
  // In local_dir, bytes kept are resumed only when they came from the same ETag and commit (no
  // ETag and no commit: nothing to tell them apart, so never).
  std::optional<std::string> key;
  if (!options_.local_dir.empty())
    key = f.etag.empty() && f.commit.empty() ? "" : fmt::format("etag {}\ncommit {}\n", f.etag, f.commit);
  PartialFile out(partial, key);
  std::uint64_t offset = out.size();
  if (f.size && offset > *f.size) offset = 0;
  if (f.size && offset == *f.size)
    report(f, offset, offset, std::chrono::steady_clock::now(), true);
  else
    download(f, out, offset);
  out.sync();

  const std::uint64_t size = out.size();
  if (f.size && size < *f.size)
    throw Error(fmt::format("{}: download stopped after {} of {} bytes; run the command again to resume", f.resolve_url,
                            size, *f.size));
  verify(f, out);
  out.finish(target);
  return PulledFileState::Downloaded;
}

// Replaces `link` by a symlink to `target` in one step: symlink() under a random name (it never
// follows or reuses what is there), then a rename over `link`.
void replace_symlink(const fs::path& target, const fs::path& link) {
  const fs::path tmp = create_beside(link, [&](const char* name) { return ::symlink(target.c_str(), name) == 0; });
  if (::rename(tmp.c_str(), link.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw Error(fmt::format("{}: cannot rename into place: {}", link.string(), std::strerror(err)));
  }
}

std::string hub_endpoint() {
  std::string endpoint = env("HF_ENDPOINT");
  if (endpoint.empty()) endpoint = "https://huggingface.co";
  while (!endpoint.empty() && endpoint.back() == '/') endpoint.pop_back();
  try {
    parse_url(endpoint);
  } catch (const Error& e) {
    throw Error(fmt::format("HF_ENDPOINT: {}", e.what()));
  }
  return endpoint;
}

std::string hub_token() {
  std::string token = env("HF_TOKEN");
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.front()))) token.erase(0, 1);
  if (std::any_of(token.begin(), token.end(), [](unsigned char c) { return c < 0x20 || c == 0x7f; }))
    throw Error("HF_TOKEN contains control characters");
  return token;
}

fs::path repo_cache_dir(const std::string& repo_id) {
  std::string name = "models--" + repo_id;
  if (const std::size_t slash = name.find('/'); slash != std::string::npos) name.replace(slash, 1, "--");
  return hub_cache_dir() / name;
}

PullResult pull(const std::string& repo_id, const PullOptions& options) {
  if (!is_valid_repo_id(repo_id))
    throw Error(fmt::format(
        "'{}' is not a Hugging Face repository id (expected ORG/NAME, e.g. openai/clip-vit-base-patch32)", repo_id));
  if (!is_safe_relative_path(options.revision))
    throw Error(fmt::format("'{}' is not a valid revision (a branch, tag or commit)", options.revision));
  options.check();
  const std::string endpoint = hub_endpoint();
  Puller puller(repo_id, options, endpoint, hub_token());

  // Metadata first, so that a repository without a model fails before any large download. Once
  // the hub names the commit, the other files are asked for at that commit: a push during the
  // pull cannot mix two versions.
  std::vector<RemoteFile> remote;
  std::string revision = options.revision;
  for (const std::string& file : kHubModelFiles) {
    RemoteFile f = puller.resolve(file, revision);
    if (is_safe_name(f.commit) && f.commit != revision) {
      revision = f.commit;
      if (f.exists) f = puller.resolve(file, revision);
    }
    remote.push_back(std::move(f));
  }
  auto has = [&](const char* name) {
    return std::any_of(remote.begin(), remote.end(), [&](const RemoteFile& f) { return f.name == name && f.exists; });
  };
  if (!has("config.json") && !has("open_clip_config.json"))
    throw Error(fmt::format("repository {} not found or has no CLIP model files at revision {} ({})", repo_id,
                            options.revision, endpoint));
  if (!(has("config.json") && has("model.safetensors")) &&
      !(has("open_clip_config.json") && has("open_clip_model.safetensors"))) {
    std::string found;
    for (const RemoteFile& f : remote)
      if (f.exists) found += (found.empty() ? "" : ", ") + f.name;
    throw Error(
        fmt::format("repository {} at revision {} has no complete CLIP model: it needs config.json + "
                    "model.safetensors or open_clip_config.json + open_clip_model.safetensors, and has {}",
                    repo_id, options.revision, found));
  }

  PullResult result;
  result.commit = options.revision;
  for (const RemoteFile& f : remote)
    if (!f.commit.empty()) {
      result.commit = f.commit;
      break;
    }
  const bool to_cache = options.local_dir.empty();
  if (to_cache && !is_safe_name(result.commit) && result.commit != options.revision)
    throw Error(fmt::format("{}: the hub named an invalid commit '{}'", remote.front().resolve_url, result.commit));
  const fs::path repo_dir = to_cache ? repo_cache_dir(repo_id) : fs::path();
  const fs::path dir = to_cache ? repo_dir / "snapshots" / result.commit : fs::absolute(options.local_dir);

  std::vector<fs::path> places;
  for (const RemoteFile& f : remote) {
    fs::path place;
    if (f.exists) {
      if (to_cache && !is_safe_name(f.etag))
        throw Error(fmt::format("{}: the hub sent no usable ETag to name the file in the cache; use PullOptions::local_dir instead",
                                f.resolve_url));
      place = to_cache ? repo_dir / "blobs" / f.etag : dir / f.name;
      const PulledFileState state = puller.fetch(f, place);
      result.files.push_back({f.name, state, fs::file_size(place)});
    } else {
      result.files.push_back({f.name, PulledFileState::NotInRepository, 0});
    }
    places.push_back(place);
  }

  // The snapshot appears only once every file is in place, so it is never a partial model.
  if (to_cache) {
    fs::create_directories(dir);
    for (std::size_t i = 0; i < remote.size(); ++i)
      if (remote[i].exists) replace_symlink(places[i].lexically_relative(dir), dir / remote[i].name);
    sync_folder(dir);
    if (result.commit != options.revision) {
      const fs::path ref = repo_dir / "refs" / options.revision;
      fs::create_directories(ref.parent_path());
      write_file_atomic(ref, result.commit);
    }
  }
  result.model_dir = dir;
  return result;
}

}  // namespace

fs::path hub_cache_dir() {
  if (const std::string dir = env("HF_HUB_CACHE"); !dir.empty()) return fs::absolute(dir);
  if (const std::string dir = env("HF_HOME"); !dir.empty()) return fs::absolute(fs::path(dir) / "hub");
  if (const std::string dir = env("XDG_CACHE_HOME"); !dir.empty())
    return fs::absolute(fs::path(dir) / "huggingface" / "hub");
  if (const std::string dir = env("HOME"); !dir.empty()) return fs::path(dir) / ".cache" / "huggingface" / "hub";
  throw Error("cannot find the Hugging Face cache: set HF_HUB_CACHE or HOME");
}

PullResult pull_model(const std::string& repo_id, const PullOptions& options) {
  try {
    return pull(repo_id, options);
  } catch (const fs::filesystem_error& e) {  // a folder that cannot be created, a full disk
    throw Error(fmt::format("{}: {}", e.path1().string(), e.code().message()));
  }
}

std::optional<fs::path> find_pulled_model(const std::string& repo_id, const std::string& revision) {
  if (!is_valid_repo_id(repo_id) || !is_safe_relative_path(revision)) return std::nullopt;
  fs::path repo_dir;
  try {
    repo_dir = repo_cache_dir(repo_id);
  } catch (const Error&) {
    return std::nullopt;
  }
  std::string commit = revision;
  const fs::path ref = repo_dir / "refs" / revision;
  std::error_code ec;
  if (fs::is_regular_file(ref, ec)) {
    commit = read_file(ref, kMaxSmallFileBytes);
    while (!commit.empty() && std::isspace(static_cast<unsigned char>(commit.back()))) commit.pop_back();
    if (!is_safe_name(commit)) return std::nullopt;
  }
  const fs::path snapshot = repo_dir / "snapshots" / commit;
  if (!fs::is_directory(snapshot, ec)) return std::nullopt;
  return snapshot;
}

std::filesystem::path resolve_model_dir(const std::string& model) {
  std::error_code ec;
  if (std::filesystem::is_directory(model, ec)) return model;
  return find_pulled_model(model).value_or(std::filesystem::path(model));
}

}  // namespace fmloc
