#pragma once
// Downloads CLIP model folders from a Hugging Face model repository into the hub's standard cache
// (the one huggingface_hub and transformers use), or straight into a folder.
//
//   PullResult r = pull_model("openai/clip-vit-base-patch32", {});
//   ClipModel model = ClipModel::load(r.model_dir);
//
// The environment chooses the hub and the cache, as for huggingface_hub:
//   HF_ENDPOINT   the hub (default https://huggingface.co)
//   HF_TOKEN      access token for private and gated repositories, sent only to the hub's own host
//   HF_HUB_CACHE  the cache; else $HF_HOME/hub, else $XDG_CACHE_HOME/huggingface/hub, else ~/.cache/huggingface/hub
//
// Cache layout of repository ORG/NAME:
//   models--ORG--NAME/blobs/ETAG               the files' bytes, named by their ETag (sha256 for LFS files)
//   models--ORG--NAME/snapshots/COMMIT/FILE    relative symlinks to the blobs: the model folder
//   models--ORG--NAME/refs/REVISION            the commit REVISION pointed to at the last pull
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fmloc/export.hpp"

namespace fmloc {

// The files of a model repository that a CLIP model folder uses, in download order.
FMLOC_API extern const std::vector<std::string> kHubModelFiles;

struct FMLOC_API DownloadProgress {
  std::string file;
  std::uint64_t bytes_done = 0;    // of the whole file, the resumed part included
  std::uint64_t bytes_total = 0;   // 0 when the hub gave no size
  std::uint64_t resumed_from = 0;  // bytes kept from an interrupted earlier download
  double seconds = 0;              // since this file's request started
  bool finished = false;           // the last call for this file: all bytes arrived
};
// Called as bytes arrive (often: throttle the drawing); false stops the download, which the next
// pull resumes.
using DownloadCallback = std::function<bool(const DownloadProgress&)>;

struct FMLOC_API PullOptions {
  std::string revision = "main";    // branch, tag or commit
  std::filesystem::path local_dir;  // not empty: the files go straight into local_dir/FILE, not the cache
  DownloadCallback progress;
  // A request that receives no byte for this long fails (what arrived is kept for the next pull to
  // resume). A stall limit, not a deadline for the whole download: a 1.7 GB checkpoint on a slow
  // line takes its time. Tests make it short.
  double stall_timeout_s = 60;
  // Throws fmloc::Error naming the first option out of range as Struct::field (options.hpp's table).
  void check() const;
};

enum class PulledFileState {
  Downloaded,       // fetched (or its interrupted download resumed) and verified
  AlreadyComplete,  // already in place with the size and checksum the hub gives
  NotInRepository,  // the repository has no such file (404)
};

struct FMLOC_API PulledFile {
  std::string name;
  PulledFileState state;
  std::uint64_t size = 0;  // bytes; 0 for NotInRepository
};

struct FMLOC_API PullResult {
  std::filesystem::path model_dir;  // the snapshot folder, or local_dir: what --model takes
  std::string commit;               // the hub's X-Repo-Commit, else the revision
  std::vector<PulledFile> files;    // one per kHubModelFiles entry, in that order
};

// Downloads the kHubModelFiles the repository has from
// {endpoint}/{repo_id}/resolve/{revision}/{file}, following the hub's redirects to its CDN.
// Every file is written to FILE.incomplete first (resumed with a Range request when one is left
// from an interrupted run of the same file: in the cache its name is the ETag, in local_dir a
// FILE.incomplete.meta beside it records the ETag and commit), checked against the size and
// checksum the hub announces (the sha256 of an LFS file, else the git blob SHA-1 its ETag is), then
// renamed into place; a checksum mismatch, or a server sending more bytes than it announced,
// removes the download. Files already complete are not fetched. FILE.incomplete is never written
// through a symbolic link.
// Throws fmloc::Cancelled when progress returned false, and fmloc::Error for an invalid repository
// id, a refused token (401/403), an unreachable server, an interrupted, stalled or corrupted
// download, a size header that is not a number, a FILE.incomplete that is a symbolic link, and a
// repository without a loadable pair (config.json + model.safetensors or open_clip_config.json +
// open_clip_model.safetensors).
// Messages name the URL, never the token.
FMLOC_API PullResult pull_model(const std::string& repo_id, const PullOptions& options);

// The cache folder chosen by the environment (see above); throws fmloc::Error when neither
// HF_HUB_CACHE, HF_HOME, XDG_CACHE_HOME nor HOME is set.
FMLOC_API std::filesystem::path hub_cache_dir();

// The snapshot folder of a repository already pulled into the cache: refs/{revision} names the
// commit, snapshots/{commit} is the folder (a revision that is itself a commit is looked up
// directly). nullopt when repo_id is not a valid repository id or was not pulled at that revision.
// For --model: a directory of that name exists -> use the directory (it wins); else this.
FMLOC_API std::optional<std::filesystem::path> find_pulled_model(const std::string& repo_id,
                                                       const std::string& revision = "main");

// What --model names: the folder when one exists, else the snapshot of a repository id pulled
// into the cache, else the text itself (for the loader's "not a model directory" message).
FMLOC_API std::filesystem::path resolve_model_dir(const std::string& model);

}  // namespace fmloc
