// End-to-end tests of `fmloc models pull`: the real executable against a stand-in hub on
// 127.0.0.1 serving the tiny-a reference model under the Hugging Face URL layout.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <memory>

#include "clip/model_files.hpp"
#include "fmloc/hub.hpp"
#include "hub_test_server.hpp"
#include "fmloc/core.hpp"
#include "io/sha256.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::HubTestServer;
using test::run_cli;

constexpr const char* kRepo = "test-org/tiny-clip";
const std::vector<std::string> kHfFiles = {"config.json", "model.safetensors", "preprocessor_config.json", "vocab.json",
                                           "merges.txt"};

fs::path tiny_a() { return test::clip_testdata() / "tiny-a"; }

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// Each test gets its own cache folder and hub; the environment is what the spawned fmloc reads.
class ModelsPull : public testing::Test {
 protected:
  void SetUp() override {
    ::setenv("HF_HUB_CACHE", cache_.path().c_str(), 1);
    ::unsetenv("HF_TOKEN");
  }
  void TearDown() override {
    for (const char* name : {"HF_HUB_CACHE", "HF_ENDPOINT", "HF_TOKEN"}) ::unsetenv(name);
  }

  // A hub whose repository kRepo has these files of tiny-a; HF_ENDPOINT points to it.
  std::unique_ptr<HubTestServer> serve(const std::vector<std::string>& files = kHubModelFiles) {
    auto server = std::make_unique<HubTestServer>(kRepo, tiny_a(), files);
    ::setenv("HF_ENDPOINT", server->endpoint().c_str(), 1);
    return server;
  }
  test::CommandResult pull(std::vector<std::string> extra = {}, const std::string& repo = kRepo) {
    std::vector<std::string> args = {"models", "pull", repo};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_cli(args);
  }
  fs::path repo_dir() const { return cache_.path() / "models--test-org--tiny-clip"; }
  fs::path snapshot() const { return repo_dir() / "snapshots" / HubTestServer::kCommit; }

  test::TempDir cache_;
};

TEST_F(ModelsPull, SnapshotLoadsAsAModelWithTheOriginalFiles) {
  const auto hub = serve();
  const auto r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, snapshot().string() + "\n");
  for (const std::string& file : kHubModelFiles) {
    const fs::path link = snapshot() / file;
    ASSERT_TRUE(fs::is_symlink(link)) << file;
    EXPECT_TRUE(fs::read_symlink(link).is_relative()) << file;
    EXPECT_EQ(fs::read_symlink(link).parent_path(), fs::path("../../blobs")) << file;
    EXPECT_EQ(sha256_file_hex(link), sha256_file_hex(tiny_a() / file)) << file;
  }
  EXPECT_TRUE(fs::is_regular_file(repo_dir() / "blobs" / sha256_file_hex(tiny_a() / "model.safetensors")));
  EXPECT_EQ(read_file(repo_dir() / "refs" / "main"), HubTestServer::kCommit);
  EXPECT_TRUE(contains(r.err, "model.safetensors")) << r.err;
  // After the first answer names the commit, the rest is asked for at that commit.
  const auto paths = hub->hub_paths();
  ASSERT_FALSE(paths.empty());
  EXPECT_EQ(paths.front(), "/test-org/tiny-clip/resolve/main/config.json");
  for (std::size_t i = 1; i < paths.size(); ++i) EXPECT_TRUE(contains(paths[i], HubTestServer::kCommit)) << paths[i];

  test::TempDir out;
  const auto embed = run_cli({"embed", "--model", snapshot().string(), "--threads", "1", "--text", "hello", "--out",
                              (out / "e.safetensors").string()});
  EXPECT_EQ(embed.exit_code, 0) << embed.err;
}

TEST_F(ModelsPull, FindPulledModelResolvesAfterAPull) {
  const auto hub = serve(kHfFiles);
  EXPECT_EQ(find_pulled_model(kRepo), std::nullopt);
  ASSERT_EQ(pull().exit_code, 0);
  EXPECT_EQ(find_pulled_model(kRepo), snapshot());
  EXPECT_EQ(find_pulled_model(kRepo, HubTestServer::kCommit), snapshot());
  EXPECT_EQ(find_pulled_model(kRepo, "v2"), std::nullopt);
  EXPECT_EQ(find_pulled_model("test-org/other"), std::nullopt);
  EXPECT_EQ(find_pulled_model("../test-org"), std::nullopt);
  EXPECT_EQ(find_pulled_model(kRepo, "../main"), std::nullopt);
  // --model takes the pulled repository id.
  const auto tokens = run_cli({"tokenize", "--model", kRepo, "--", "hello"});
  EXPECT_EQ(tokens.exit_code, 0) << tokens.err;
  EXPECT_EQ(tokens.out, "[49406, 3306, 49407]\n");
}

TEST_F(ModelsPull, DirPutsTheFilesStraightIntoTheFolderAndRerunsSkipThem) {
  const auto hub = serve(kHfFiles);
  hub->set_relative_redirects(true);  // Location /cdn/... on the hub itself
  test::TempDir dir;
  auto r = pull({"--dir", dir.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, dir.path().string() + "\n");
  for (const std::string& file : kHfFiles) {
    EXPECT_FALSE(fs::is_symlink(dir / file)) << file;
    EXPECT_EQ(sha256_file_hex(dir / file), sha256_file_hex(tiny_a() / file)) << file;
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 5);  // no .incomplete left
  EXPECT_FALSE(fs::exists(repo_dir()));
  EXPECT_EQ(hub->cdn_ranges(), std::vector<std::string>{""});

  r = pull({"--dir", dir.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "model.safetensors            already complete")) << r.err;
  EXPECT_EQ(hub->cdn_ranges().size(), 1u);  // nothing downloaded again
}

TEST_F(ModelsPull, SkipsFilesTheRepositoryLacks) {
  const auto hub = serve(kHfFiles);
  const auto r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "open_clip_model.safetensors  not in the repository, skipped")) << r.err;
  EXPECT_TRUE(fs::exists(snapshot() / "model.safetensors"));
  for (const char* missing : {"open_clip_config.json", "open_clip_model.safetensors", "tokenizer_config.json"})
    EXPECT_FALSE(fs::exists(snapshot() / missing) || fs::is_symlink(snapshot() / missing)) << missing;
}

TEST_F(ModelsPull, OpenClipOnlyRepositoryIsAModelToo) {
  const auto hub = serve({"open_clip_config.json", "open_clip_model.safetensors"});
  const auto r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(locate_model_files(snapshot(), WeightLayout::Auto).layout, WeightLayout::OpenClip);
  EXPECT_EQ(sha256_file_hex(snapshot() / "open_clip_model.safetensors"),
            sha256_file_hex(tiny_a() / "open_clip_model.safetensors"));
}

TEST_F(ModelsPull, InterruptedDownloadResumesWithARangeRequest) {
  const auto hub = serve(kHfFiles);
  hub->set_cdn_fault(HubTestServer::CdnFault::DropHalfwayOnce);
  const std::string sha = sha256_file_hex(tiny_a() / "model.safetensors");
  const fs::path partial = repo_dir() / "blobs" / (sha + ".incomplete");

  auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "model.safetensors")) << r.err;
  EXPECT_TRUE(contains(r.err, "run the command again to resume")) << r.err;
  ASSERT_TRUE(fs::exists(partial));
  const std::uint64_t kept = fs::file_size(partial);
  EXPECT_GT(kept, 0u);
  EXPECT_LT(kept, fs::file_size(tiny_a() / "model.safetensors"));
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / sha));
  EXPECT_FALSE(fs::exists(snapshot()));  // no half model

  r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "resumed at")) << r.err;
  EXPECT_EQ(hub->cdn_ranges(), (std::vector<std::string>{"", "bytes=" + std::to_string(kept) + "-"}));
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_EQ(sha256_file_hex(snapshot() / "model.safetensors"), sha256_file_hex(tiny_a() / "model.safetensors"));
}

TEST_F(ModelsPull, RestartsWhenTheServerIgnoresTheRange) {
  const auto hub = serve(kHfFiles);
  hub->set_cdn_fault(HubTestServer::CdnFault::DropHalfwayOnce);
  test::TempDir dir;
  ASSERT_EQ(pull({"--dir", dir.path().string()}).exit_code, 1);
  const std::uint64_t kept = fs::file_size(dir / "model.safetensors.incomplete");
  hub->set_cdn_fault(HubTestServer::CdnFault::IgnoreRange);
  const auto r = pull({"--dir", dir.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The partial of the same file and commit is resumed; the 200 with the whole file restarts it.
  EXPECT_EQ(hub->cdn_ranges(), (std::vector<std::string>{"", "bytes=" + std::to_string(kept) + "-"}));
  EXPECT_EQ(sha256_file_hex(dir / "model.safetensors"), sha256_file_hex(tiny_a() / "model.safetensors"));
  EXPECT_FALSE(fs::exists(dir / "model.safetensors.incomplete"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 5);  // nor its .meta
}

TEST_F(ModelsPull, CorruptedByteIsDetectedAndNothingIsLeftInPlace) {
  const auto hub = serve(kHfFiles);
  hub->set_cdn_fault(HubTestServer::CdnFault::FlipOneByte);
  std::string flipped = read_file(tiny_a() / "model.safetensors");
  flipped[flipped.size() / 2] ^= 0x01;
  const std::string expected = sha256_file_hex(tiny_a() / "model.safetensors");

  const auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(
      contains(r.err, "model.safetensors: sha256 mismatch: expected " + expected + ", got " + sha256_hex(flipped)))
      << r.err;
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / expected));
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / (expected + ".incomplete")));
  EXPECT_FALSE(fs::exists(snapshot()));
  EXPECT_EQ(find_pulled_model(kRepo), std::nullopt);
}

TEST_F(ModelsPull, PartialFromAnotherRevisionIsNotSplicedIn) {
  // Revision v2 changes config.json but not its size ("float16" -> "float32").
  std::string v2_config = read_file(tiny_a() / "config.json");
  const std::size_t at = v2_config.find("float16");
  ASSERT_NE(at, std::string::npos);
  v2_config.replace(at, 7, "float32");
  const auto hub = serve(kHfFiles);
  hub->add_revision("v2", "fedcba9876543210fedcba9876543210fedcba98", {{"config.json", v2_config}});
  test::TempDir dir;

  // A pull of main stopped once config.json's bytes arrived: its FILE.incomplete holds main's file.
  PullOptions options;
  options.local_dir = dir.path();
  options.progress = [](const DownloadProgress& p) { return p.file != "config.json"; };
  EXPECT_THROW(pull_model(kRepo, options), Cancelled);
  ASSERT_EQ(fs::file_size(dir / "config.json.incomplete"), v2_config.size());

  const auto r = pull({"--revision", "v2", "--dir", dir.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(dir / "config.json"), v2_config);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 5);  // no .incomplete left
}

TEST_F(ModelsPull, SmallFileIsCheckedAgainstItsGitBlobEtag) {
  EXPECT_EQ(git_blob_sha1_hex("hello\n"), "ce013625030ba8dba906f756967f9e9ca394464a");  // git hash-object
  const auto hub = serve(kHfFiles);
  hub->corrupt_small_files(true);
  const std::string config = read_file(tiny_a() / "config.json");
  std::string flipped = config;
  flipped[flipped.size() / 2] ^= 0x01;
  const std::string expected = git_blob_sha1_hex(config);

  auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "/config.json: git blob sha1 mismatch: expected " + expected + ", got " +
                                  git_blob_sha1_hex(flipped) + "; removed the corrupted download"))
      << r.err;
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / expected));
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / (expected + ".incomplete")));
  EXPECT_FALSE(fs::exists(snapshot()));

  test::TempDir dir;
  r = pull({"--dir", dir.path().string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "git blob sha1 mismatch")) << r.err;
  EXPECT_TRUE(fs::is_empty(dir.path()));

  hub->corrupt_small_files(false);
  r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(repo_dir() / "blobs" / expected), config);
  EXPECT_EQ(read_file(snapshot() / "config.json"), config);
}

TEST_F(ModelsPull, ServerSendingMoreThanItAnnouncedIsStoppedAtTheSize) {
  const auto hub = serve(kHfFiles);
  hub->set_cdn_fault(HubTestServer::CdnFault::SendsMore);  // the file, then 256 MiB more
  const std::uint64_t size = fs::file_size(tiny_a() / "model.safetensors");
  const std::string sha = sha256_file_hex(tiny_a() / "model.safetensors");

  const auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "/model.safetensors (via http://127.0.0.1:")) << r.err;
  EXPECT_TRUE(contains(r.err, "the server sends more than the " + std::to_string(size) +
                                  " bytes announced for the file; stopped and removed the download"))
      << r.err;
  // The client stopped reading at the size: what the CDN got rid of is the file and what the
  // sockets' buffers hold, far from the 256 MiB it had to send.
  EXPECT_LT(hub->cdn_bytes_sent(), size + (32u << 20));
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / sha));
  EXPECT_FALSE(fs::exists(repo_dir() / "blobs" / (sha + ".incomplete")));
  EXPECT_FALSE(fs::exists(snapshot()));
}

// Without Content-Length, X-Linked-Size or a checksum ETag nothing bounds a download but the cap
// on such files (kMaxSmallFileBytes): the small files of a model folder fit, 200 MB of
// "config.json" does not, and is neither kept nor read to its end.
TEST_F(ModelsPull, DownloadWithoutAnnouncedSizeIsCappedNamingTheFileAndTheCap) {
  const auto hub = serve(kHfFiles);
  hub->send_small_files_unsized(std::uint64_t{200} << 20);
  auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "/config.json: config.json has no announced size and the server sends more than 16 "
                              "MiB, the most fmloc downloads of a file without one; stopped and removed the download"))
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_LT(hub->hub_unsized_bytes_sent(), (std::uint64_t{16} << 20) + (32u << 20));
  EXPECT_FALSE(fs::exists(snapshot()));
  if (fs::exists(repo_dir() / "blobs"))
    for (const auto& entry : fs::directory_iterator(repo_dir() / "blobs"))
      EXPECT_LT(fs::file_size(entry.path()), std::uint64_t{16} << 20) << entry.path();

  // The real small files, unsized, fit under the cap.
  hub->send_small_files_unsized(std::uint64_t{0});
  r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const std::string& file : kHfFiles)
    EXPECT_EQ(sha256_file_hex(snapshot() / file), sha256_file_hex(tiny_a() / file)) << file;
}

TEST_F(ModelsPull, SizeHeaderThatIsNotANumberFailsNamingTheUrl) {
  const auto hub = serve(kHfFiles);
  for (const std::string& size : std::vector<std::string>{"99999999999999999999999", "12abc", "-1", "0x10"}) {
    hub->set_linked_size(size);
    const auto r = pull();
    EXPECT_EQ(r.exit_code, 1) << size << ": " << r.err;  // not 3, "internal error"
    EXPECT_TRUE(contains(r.err, "/model.safetensors: the server sent an invalid X-Linked-Size '" + size + "'"))
        << r.err;
  }
  EXPECT_FALSE(fs::exists(snapshot()));
}

TEST_F(ModelsPull, SymlinkPlantedAtTheIncompleteFileIsNotWrittenThrough) {
  const auto hub = serve(kHfFiles);
  test::TempDir outside;
  const std::string precious = "precious bytes that are not a model\n";
  test::write_bytes(outside / "victim", precious);
  const std::string sha = sha256_file_hex(tiny_a() / "model.safetensors");
  fs::create_directories(repo_dir() / "blobs");
  fs::create_symlink(outside / "victim", repo_dir() / "blobs" / (sha + ".incomplete"));

  auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, sha + ".incomplete: is a symbolic link; refusing to download through it")) << r.err;
  EXPECT_EQ(read_file(outside / "victim"), precious);
  EXPECT_FALSE(fs::exists(snapshot()));

  test::TempDir dir;
  fs::create_symlink(outside / "victim", dir / "config.json.incomplete");
  r = pull({"--dir", dir.path().string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "config.json.incomplete: is a symbolic link")) << r.err;
  EXPECT_EQ(read_file(outside / "victim"), precious);
  EXPECT_FALSE(fs::exists(dir / "config.json"));
}

TEST_F(ModelsPull, NothingPlantedAtATemporaryNameRedirectsTheCacheWrites) {
  // The names a pull in this process would have used for its temporaries, PATH.tmp-PID: a
  // symlink to a file outside the cache at refs/main's, a folder at a snapshot link's.
  const auto hub = serve(kHfFiles);
  test::TempDir outside;
  test::write_bytes(outside / "victim", "precious");
  const std::string pid = std::to_string(::getpid());
  fs::create_directories(repo_dir() / "refs");
  fs::create_symlink(outside / "victim", repo_dir() / "refs" / ("main.tmp-" + pid));
  fs::create_directories(snapshot() / ("config.json.tmp-" + pid) / "keep");

  const PullResult result = pull_model(kRepo, {});
  EXPECT_EQ(result.model_dir, snapshot());
  EXPECT_EQ(read_file(outside / "victim"), "precious");
  EXPECT_EQ(read_file(repo_dir() / "refs" / "main"), HubTestServer::kCommit);
  EXPECT_EQ(read_file(snapshot() / "config.json"), read_file(tiny_a() / "config.json"));
  // No temporary of this pull is left; the planted ones are not the pull's to remove.
  for (const fs::path& folder : {repo_dir() / "refs", snapshot()})
    for (const auto& entry : fs::directory_iterator(folder)) {
      const std::string name = entry.path().filename().string();
      EXPECT_TRUE(!contains(name, ".tmp-") || contains(name, ".tmp-" + pid)) << entry.path();
    }
}

TEST_F(ModelsPull, StalledDownloadFailsAfterTheStallTimeoutAndKeepsThePartial) {
  const auto hub = serve(kHfFiles);
  hub->set_cdn_fault(HubTestServer::CdnFault::DropHalfwayOnce);
  const std::string sha = sha256_file_hex(tiny_a() / "model.safetensors");
  const fs::path partial = repo_dir() / "blobs" / (sha + ".incomplete");
  ASSERT_EQ(pull().exit_code, 1);
  const std::uint64_t kept = fs::file_size(partial);

  // The CDN answers the resuming request's headers, then sends nothing.
  hub->set_cdn_fault(HubTestServer::CdnFault::StallAfterHeaders);
  PullOptions options;
  options.stall_timeout_s = 1;
  const auto start = std::chrono::steady_clock::now();
  const std::string error = test::error_of([&] { pull_model(kRepo, options); });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(contains(error, "/model.safetensors (via http://127.0.0.1:")) << error;
  EXPECT_TRUE(contains(error, "download interrupted after " + std::to_string(kept) + " of " +
                                  std::to_string(fs::file_size(tiny_a() / "model.safetensors")) +
                                  " bytes (no data for 1 s); run the command again to resume"))
      << error;
  EXPECT_LT(seconds, 10);
  EXPECT_EQ(fs::file_size(partial), kept);

  hub->set_cdn_fault(HubTestServer::CdnFault::None);
  const auto r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(hub->cdn_ranges().back(), "bytes=" + std::to_string(kept) + "-");
  EXPECT_EQ(sha256_file_hex(snapshot() / "model.safetensors"), sha);

  PullOptions zero;
  zero.stall_timeout_s = 0;
  EXPECT_EQ(test::error_of([&] { pull_model(kRepo, zero); }), "PullOptions::stall_timeout_s must be positive");
}

TEST_F(ModelsPull, SlowButSteadyDownloadHasNoDeadline) {
  // 5 pieces 0.5 s apart: 2 s in all, longer than the 1 s stall limit, which no gap reaches.
  const auto hub = serve(kHfFiles);
  hub->set_cdn_fault(HubTestServer::CdnFault::Trickle);
  PullOptions options;
  options.stall_timeout_s = 1;
  const auto start = std::chrono::steady_clock::now();
  const PullResult result = pull_model(kRepo, options);
  EXPECT_GT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.5);
  EXPECT_EQ(sha256_file_hex(result.model_dir / "model.safetensors"), sha256_file_hex(tiny_a() / "model.safetensors"));
}

TEST_F(ModelsPull, MissingRepositoryRevisionOrWeightsFailClearly) {
  const auto hub = serve();
  auto r = pull({}, "test-org/nope");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "repository test-org/nope not found or has no CLIP model files at revision main"))
      << r.err;
  r = pull({"--revision", "v9"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "repository test-org/tiny-clip not found or has no CLIP model files at revision v9"))
      << r.err;

  const auto configs_only = serve({"config.json", "open_clip_config.json"});
  r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "has no complete CLIP model")) << r.err;
  EXPECT_FALSE(fs::exists(repo_dir()));  // nothing fetched
}

TEST_F(ModelsPull, RefusedTokenIsNeverPrinted) {
  const auto hub = serve();
  hub->refuse_with(401);
  ::setenv("HF_TOKEN", "hf_SecretToken123", 1);
  auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "/test-org/tiny-clip/resolve/main/config.json: HTTP 401")) << r.err;
  EXPECT_TRUE(contains(r.err, "HF_TOKEN was not accepted")) << r.err;
  EXPECT_FALSE(contains(r.out + r.err, "SecretToken")) << r.err;
  EXPECT_EQ(hub->authorizations(false).front(), "Bearer hf_SecretToken123");

  hub->refuse_with(403);
  r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "HTTP 403")) << r.err;
  EXPECT_TRUE(contains(r.err, "gated")) << r.err;
  EXPECT_FALSE(contains(r.out + r.err, "SecretToken")) << r.err;
}

TEST_F(ModelsPull, TokenGoesToTheHubButNotToItsCdn) {
  const auto hub = serve(kHfFiles);
  ::setenv("HF_TOKEN", "hf_SecretToken123", 1);
  const auto r = pull();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(contains(r.out + r.err, "SecretToken")) << r.err;
  EXPECT_EQ(hub->authorizations(false).size(), hub->hub_paths().size());
  EXPECT_TRUE(hub->authorizations(true).empty());
}

TEST_F(ModelsPull, UnreachableServerAndBadArgumentsFailClearly) {
  ::setenv("HF_ENDPOINT", "http://127.0.0.1:1", 1);
  auto r = pull();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "cannot reach http://127.0.0.1:1/test-org/tiny-clip/resolve/main/config.json")) << r.err;
  r = pull({}, "../etc");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "'../etc' is not a Hugging Face repository id")) << r.err;
  r = run_cli({"models", "pull"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "give the repository id")) << r.err;
}

}  // namespace
}  // namespace fmloc
