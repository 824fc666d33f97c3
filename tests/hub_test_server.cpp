#include "hub_test_server.hpp"

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <string_view>
#include <thread>

#include "io/mapped_file.hpp"
#include "io/sha256.hpp"

namespace fmloc::test {

namespace {

bool is_lfs(const std::string& file) {
  return file.size() > 12 && file.compare(file.size() - 12, 12, ".safetensors") == 0;
}

// One httplib server listening on an ephemeral port of 127.0.0.1 in its own thread.
struct RunningServer {
  httplib::Server server;
  int port = 0;
  std::thread thread;

  void start() {
    port = server.bind_to_any_port("127.0.0.1");
    if (port <= 0) throw std::runtime_error("test hub: cannot bind 127.0.0.1");
    thread = std::thread([this] { server.listen_after_bind(); });
  }
  ~RunningServer() {
    if (!thread.joinable()) return;
    // stop() does nothing before the accept loop has started.
    while (!server.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    server.stop();
    thread.join();
  }
};

struct HubFile {
  MappedFile mapped;   // the bytes of a file of the model folder
  std::string owned;   // or of a file a test made
  std::string_view bytes;
  std::string sha256;
  std::string git_sha1;  // git's blob id: the hub's ETag of a small file

  void set_bytes(std::string_view b) {
    bytes = b;
    sha256 = sha256_hex(bytes);
    git_sha1 = git_blob_sha1_hex(bytes);
  }
};

// Each file is mapped and hashed once per test run, which keeps every test fast.
const HubFile& load_file(const std::filesystem::path& path) {
  static std::mutex mutex;
  static std::map<std::filesystem::path, HubFile> cache;
  std::lock_guard lock(mutex);
  auto it = cache.find(path);
  if (it == cache.end()) {
    it = cache.emplace(path, HubFile{MappedFile(path), {}, {}, {}, {}}).first;
    HubFile& file = it->second;
    file.set_bytes({reinterpret_cast<const char*>(file.mapped.data()), file.mapped.size()});
  }
  return it->second;
}

// The LFS pointer git keeps for an LFS file; the hub's ETag of an LFS file is its git blob id.
std::string lfs_pointer(const HubFile& file) {
  return "version https://git-lfs.github.com/spec/v1\noid sha256:" + file.sha256 + "\nsize " +
         std::to_string(file.bytes.size()) + "\n";
}

// Serves the bytes in place, not copied; httplib answers a Range request with 206 and its part.
void serve_bytes(httplib::Response& res, std::string_view bytes) {
  res.set_content_provider(bytes.size(), "application/octet-stream",
                           [bytes](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             return sink.write(bytes.data() + offset, length);
                           });
}

}  // namespace

struct HubTestServer::Impl {
  struct Revision {
    std::string commit;
    std::map<std::string, const HubFile*> files;  // by name
  };

  std::string repo_id;

  mutable std::mutex mutex;  // guards what follows: the servers' threads read and write it
  std::map<std::string, std::shared_ptr<Revision>> revisions;  // by branch, tag and commit
  std::deque<HubFile> made_files;                              // the files add_revision made
  std::map<std::string, const HubFile*> blobs;                 // the LFS files by sha256
  CdnFault fault = CdnFault::None;
  bool dropped_once = false;
  int refuse_status = 0;
  bool relative_redirects = false;
  bool corrupt_small = false;
  std::string linked_size;
  std::optional<std::uint64_t> unsized_extra;
  std::atomic<std::uint64_t> hub_unsized_sent{0};
  std::vector<std::string> cdn_ranges, hub_paths, hub_authorizations, cdn_authorizations;
  bool stopping = false;  // the servers are going: a stalled answer ends
  std::condition_variable stopping_changed;
  std::atomic<std::uint64_t> cdn_sent{0};

  RunningServer hub, cdn;  // last: they stop (and their threads end) before the rest goes

  ~Impl() {
    {
      std::lock_guard lock(mutex);
      stopping = true;
    }
    stopping_changed.notify_all();
  }

  void serve_hub(const httplib::Request& req, httplib::Response& res) {
    std::lock_guard lock(mutex);
    hub_paths.push_back(req.path);
    if (req.has_header("Authorization")) hub_authorizations.push_back(req.get_header_value("Authorization"));
    if (refuse_status != 0) {
      res.status = refuse_status;
      res.set_header("X-Error-Message", "Access to this repository is restricted.");
      return;
    }
    const std::string repo = req.matches[1], revision = req.matches[2], file = req.matches[3];
    const auto rev = revisions.find(revision);
    if (repo != repo_id || rev == revisions.end()) {
      res.status = 404;
      res.set_header("X-Error-Code", repo != repo_id ? "RepositoryNotFound" : "RevisionNotFound");
      return;
    }
    res.set_header("X-Repo-Commit", rev->second->commit);
    const auto it = rev->second->files.find(file);
    if (it == rev->second->files.end()) {
      res.status = 404;
      res.set_header("X-Error-Code", "EntryNotFound");
      return;
    }
    const HubFile& f = *it->second;
    if (is_lfs(file)) {
      const std::string cdn_path = "/cdn/" + f.sha256;
      res.set_redirect(relative_redirects ? cdn_path : "http://127.0.0.1:" + std::to_string(cdn.port) + cdn_path, 302);
      res.set_header("X-Linked-Etag", "\"" + f.sha256 + "\"");
      res.set_header("X-Linked-Size", linked_size.empty() ? std::to_string(f.bytes.size()) : linked_size);
      res.set_header("ETag", '"' + git_blob_sha1_hex(lfs_pointer(f)) + '"');
      return;
    }
    if (unsized_extra) {
      // A server that says nothing of the size: no length, an ETag that is no checksum.
      res.set_header("ETag", "\"unsized-" + f.git_sha1.substr(0, 12) + "\"");
      res.status = 200;
      const std::uint64_t extra = *unsized_extra;
      res.set_chunked_content_provider("application/octet-stream", [this, &f, extra](std::size_t offset,
                                                                                     httplib::DataSink& sink) {
        static const std::string zeros(1 << 16, '\0');
        const std::size_t end = f.bytes.size() + extra;
        if (offset >= end) {
          sink.done();
          return true;
        }
        const std::string_view piece = offset < f.bytes.size() ? f.bytes.substr(offset, zeros.size())
                                                               : std::string_view(zeros).substr(0, end - offset);
        if (!sink.write(piece.data(), piece.size())) return false;
        hub_unsized_sent += piece.size();
        return true;
      });
      return;
    }
    // The hub's ETag of a small file is its git blob sha1.
    res.set_header("ETag", '"' + f.git_sha1 + '"');
    if (corrupt_small) {
      std::string flipped(f.bytes);
      flipped[flipped.size() / 2] ^= 0x01;
      res.set_content(flipped, "application/octet-stream");
      return;
    }
    serve_bytes(res, f.bytes);
  }

  void serve_cdn(const httplib::Request& req, httplib::Response& res) {
    std::lock_guard lock(mutex);
    const auto it = blobs.find(req.matches[1]);
    if (it == blobs.end()) {
      res.status = 404;
      return;
    }
    if (req.method == "GET") cdn_ranges.push_back(req.get_header_value("Range"));
    if (req.has_header("Authorization")) cdn_authorizations.push_back(req.get_header_value("Authorization"));
    const std::string_view bytes = it->second->bytes;
    if (fault == CdnFault::DropHalfwayOnce && req.method == "GET" && !dropped_once) {
      dropped_once = true;
      // Announces the whole length, sends half, then closes the connection.
      res.set_content_provider(bytes.size(), "application/octet-stream",
                               [bytes](std::size_t offset, std::size_t, httplib::DataSink& sink) {
                                 sink.write(bytes.data() + offset, bytes.size() / 2 - offset);
                                 return false;
                               });
      return;
    }
    if (fault == CdnFault::FlipOneByte) {
      std::string flipped(bytes);
      flipped[flipped.size() / 2] ^= 0x01;
      res.set_content(flipped, "application/octet-stream");
      return;
    }
    if (fault == CdnFault::SendsMore) {
      // No length: the client has only X-Linked-Size to stop at. cdn_sent counts what the socket
      // took, so a test sees whether the client stopped reading or swallowed it all.
      res.status = 200;
      res.set_chunked_content_provider("application/octet-stream", [this, bytes](std::size_t offset,
                                                                                 httplib::DataSink& sink) {
        static const std::string zeros(1 << 16, '\0');
        const std::size_t end = bytes.size() + (std::size_t{256} << 20);
        if (offset >= end) {
          sink.done();
          return true;
        }
        const std::string_view piece =
            offset < bytes.size() ? bytes.substr(offset, zeros.size()) : std::string_view(zeros).substr(0, end - offset);
        if (!sink.write(piece.data(), piece.size())) return false;
        cdn_sent += piece.size();
        return true;
      });
      return;
    }
    if (fault == CdnFault::StallAfterHeaders) {
      // httplib sends the status line and headers before it asks the provider for bytes.
      res.set_content_provider(bytes.size(), "application/octet-stream",
                               [this](std::size_t, std::size_t, httplib::DataSink&) {
                                 std::unique_lock lock(mutex);
                                 stopping_changed.wait_for(lock, std::chrono::seconds(30), [this] { return stopping; });
                                 return false;
                               });
      return;
    }
    if (fault == CdnFault::Trickle) {
      res.set_content_provider(bytes.size(), "application/octet-stream",
                               [bytes](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                                 if (offset > 0) std::this_thread::sleep_for(std::chrono::milliseconds(500));
                                 const std::size_t piece = std::min(length, (bytes.size() + 4) / 5);
                                 return sink.write(bytes.data() + offset, piece);
                               });
      return;
    }
    if (fault == CdnFault::IgnoreRange) {
      // Without a length httplib leaves Range alone; the explicit 200 is what the client sees.
      res.status = 200;
      res.set_chunked_content_provider("application/octet-stream",
                                       [bytes](std::size_t offset, httplib::DataSink& sink) {
                                         sink.write(bytes.data() + offset, bytes.size() - offset);
                                         sink.done();
                                         return true;
                                       });
      return;
    }
    serve_bytes(res, bytes);
  }
};

HubTestServer::HubTestServer(std::string repo_id, const std::filesystem::path& model_dir,
                             const std::vector<std::string>& files)
    : impl_(std::make_unique<Impl>()) {
  impl_->repo_id = std::move(repo_id);
  auto main = std::make_shared<Impl::Revision>();
  main->commit = kCommit;
  for (const std::string& name : files) {
    const HubFile& file = load_file(model_dir / name);
    main->files[name] = &file;
    if (is_lfs(name)) impl_->blobs[file.sha256] = &file;
  }
  impl_->revisions["main"] = impl_->revisions[kCommit] = main;
  const char* kResolve = R"(/(.+)/resolve/([^/]+)/([^/]+))";
  const char* kCdn = R"(/cdn/([0-9a-f]{64}))";
  impl_->hub.server.Get(kResolve,
                        [this](const httplib::Request& req, httplib::Response& res) { impl_->serve_hub(req, res); });
  for (RunningServer* s : {&impl_->hub, &impl_->cdn})
    s->server.Get(kCdn, [this](const httplib::Request& req, httplib::Response& res) { impl_->serve_cdn(req, res); });
  impl_->hub.start();
  impl_->cdn.start();
}

HubTestServer::~HubTestServer() = default;

void HubTestServer::add_revision(const std::string& revision, const std::string& commit,
                                 const std::map<std::string, std::string>& changed) {
  std::lock_guard lock(impl_->mutex);
  auto rev = std::make_shared<Impl::Revision>(*impl_->revisions.at("main"));
  rev->commit = commit;
  for (const auto& [name, bytes] : changed) {
    HubFile& file = impl_->made_files.emplace_back();
    file.owned = bytes;
    file.set_bytes(file.owned);
    rev->files[name] = &file;
    if (is_lfs(name)) impl_->blobs[file.sha256] = &file;
  }
  impl_->revisions[revision] = impl_->revisions[commit] = rev;
}

std::string HubTestServer::endpoint() const { return "http://127.0.0.1:" + std::to_string(impl_->hub.port); }

void HubTestServer::set_cdn_fault(CdnFault fault) {
  std::lock_guard lock(impl_->mutex);
  impl_->fault = fault;
}

void HubTestServer::refuse_with(int status) {
  std::lock_guard lock(impl_->mutex);
  impl_->refuse_status = status;
}

void HubTestServer::set_relative_redirects(bool relative) {
  std::lock_guard lock(impl_->mutex);
  impl_->relative_redirects = relative;
}

void HubTestServer::corrupt_small_files(bool corrupt) {
  std::lock_guard lock(impl_->mutex);
  impl_->corrupt_small = corrupt;
}

void HubTestServer::set_linked_size(const std::string& value) {
  std::lock_guard lock(impl_->mutex);
  impl_->linked_size = value;
}

void HubTestServer::send_small_files_unsized(std::optional<std::uint64_t> extra_zeros) {
  std::lock_guard lock(impl_->mutex);
  impl_->unsized_extra = extra_zeros;
}

std::uint64_t HubTestServer::hub_unsized_bytes_sent() const { return impl_->hub_unsized_sent; }

std::vector<std::string> HubTestServer::cdn_ranges() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->cdn_ranges;
}

std::vector<std::string> HubTestServer::hub_paths() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->hub_paths;
}

std::vector<std::string> HubTestServer::authorizations(bool cdn) const {
  std::lock_guard lock(impl_->mutex);
  return cdn ? impl_->cdn_authorizations : impl_->hub_authorizations;
}

std::uint64_t HubTestServer::cdn_bytes_sent() const { return impl_->cdn_sent; }

}  // namespace fmloc::test
