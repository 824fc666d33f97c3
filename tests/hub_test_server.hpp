#pragma once
// A stand-in for the Hugging Face hub on 127.0.0.1 (ephemeral ports, own threads), serving some
// files of a model folder under the hub's URL layout /{repo}/resolve/{revision}/{file} as the hub
// does: small files with 200 + ETag (their git blob SHA-1) + X-Repo-Commit; *.safetensors (LFS
// files) with a 302 carrying X-Linked-Etag (the sha256), X-Linked-Size and X-Repo-Commit to a
// second "CDN" server that serves the bytes at /cdn/{sha256} and answers Range requests with 206.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fmloc::test {

class HubTestServer {
 public:
  static constexpr const char* kCommit = "0123456789abcdef0123456789abcdef01234567";

  enum class CdnFault {
    None,
    DropHalfwayOnce,    // the first download stops after half the bytes (the connection closes)
    FlipOneByte,        // every download has its middle byte flipped
    IgnoreRange,        // answers 200 with the whole file, whatever Range asks for
    SendsMore,          // streams the file (chunked, no length), then up to 256 MiB of zeros more
    StallAfterHeaders,  // sends the status and headers, then nothing until the server stops
    Trickle,            // sends the file in 5 pieces 0.5 s apart
  };

  // The repository repo_id at revisions "main" and kCommit has `files` of `model_dir` (only read).
  HubTestServer(std::string repo_id, const std::filesystem::path& model_dir, const std::vector<std::string>& files);
  ~HubTestServer();
  HubTestServer(const HubTestServer&) = delete;
  HubTestServer& operator=(const HubTestServer&) = delete;

  // Another revision (a branch or tag name) at `commit`: the same files, but those in `changed`
  // (name -> bytes) have these bytes.
  void add_revision(const std::string& revision, const std::string& commit,
                    const std::map<std::string, std::string>& changed);

  std::string endpoint() const;  // http://127.0.0.1:PORT, for HF_ENDPOINT
  void set_cdn_fault(CdnFault fault);
  void refuse_with(int status);                // answer every hub request with 401 or 403
  void set_relative_redirects(bool relative);  // Location /cdn/{sha} on the hub itself
  // Small files come with their middle byte flipped (their ETag and length stay the true ones).
  void corrupt_small_files(bool corrupt);
  // The X-Linked-Size header of LFS files says this instead of their size ("": the true size).
  void set_linked_size(const std::string& value);
  // Small files come chunked (no Content-Length), with an ETag that is no checksum, followed by
  // `extra_zeros` zero bytes; nullopt: as the hub sends them.
  void send_small_files_unsized(std::optional<std::uint64_t> extra_zeros);

  // What the servers saw, in order.
  std::vector<std::string> cdn_ranges() const;              // the Range header of each CDN download, "" when none
  std::vector<std::string> hub_paths() const;               // every hub request's path
  std::vector<std::string> authorizations(bool cdn) const;  // non-empty Authorization headers
  std::uint64_t cdn_bytes_sent() const;                     // body bytes the CDN wrote under SendsMore
  std::uint64_t hub_unsized_bytes_sent() const;             // body bytes the hub wrote of unsized small files

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmloc::test
