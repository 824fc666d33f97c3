#pragma once
// What every part of fmloc shares: its errors and warnings, camera poses, progress callbacks and
// the map build's profile, the escaping of untrusted text for a terminal, and how it reads and
// writes files.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include "fmloc/export.hpp"

namespace fmloc {

// ---- Errors -------------------------------------------------------------------------------------

// The exceptions fmloc throws. Error is for bad input: a file that is not what it should be, a
// wrong shape, an unreachable server, an option out of range. Its message is a single line that
// names the file or option (as Struct::field) and the problem.
class FMLOC_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The work stopped because a progress callback returned false. Whatever was finished is kept: a
// stopped map build or download resumes when it runs again.
class FMLOC_API Cancelled : public Error {
 public:
  using Error::Error;
};

// ---- Warnings -----------------------------------------------------------------------------------

// Where fmloc's warnings go. The library itself never prints: without a callback they are dropped.
//
//   fmloc::set_log_callback([](fmloc::LogLevel, std::string_view message) {
//     std::fprintf(stderr, "fmloc: warning: %.*s\n", int(message.size()), message.data());
//   });
enum class LogLevel {
  Warning,  // the work goes on, but not quite as asked (a language model named no room, ...)
};

using LogCallback = std::function<void(LogLevel level, std::string_view message)>;

// Replaces the callback for every fmloc call of the process (an empty one drops the messages). It
// may be called from any thread fmloc works on, one message at a time.
FMLOC_API void set_log_callback(LogCallback callback);

// ---- Poses --------------------------------------------------------------------------------------

// A camera pose: camera-to-world, metres, Hamilton quaternion stored x, y, z, w.
struct FMLOC_API Pose {
  std::array<double, 3> t;  // camera position in the world, metres
  std::array<double, 4> q;  // camera-to-world rotation: x, y, z, w, unit norm
  bool operator==(const Pose&) const = default;
};

// ---- Progress, cancelling and profiles ----------------------------------------------------------

// How long work reports its progress and is stopped: a callback that returns false makes the call
// throw fmloc::Cancelled. Used by the pipeline (fmloc.hpp), align.hpp and patchnetvlad.hpp.
struct FMLOC_API Progress {
  enum class Step {
    Build,          // map build: frames described (and given local features)
    Describe,       // query frames encoded and described
    LocalFeatures,  // query frames' local features extracted (align: both recordings' images)
    Verify,         // query frames' candidates verified with local features (align: each query image
                    // checked against every reference image)
    NetVlad,        // map build --netvlad: frames given NetVLAD and patch descriptors
  };
  Step step;
  int done = 0, total = 0;  // frames
  int processed = 0;        // frames this call worked on (a resumed build skips some), for a rate
  double seconds = 0;       // since the step began
};
// Returns false to stop the work: the call then throws fmloc::Cancelled.
using ProgressCallback = std::function<bool(const Progress&)>;

// Where the time of a map build went (fmloc::build_map, `fmloc map build --profile`).
// Seconds of wall time. The images are decoded, preprocessed and given local features on a
// prefetch thread while the encoder runs the batch before, so those three overlap encode_s and the
// stages add up to more than total_s; wait_s is the time the encoder waited for that thread.
struct FMLOC_API MapBuildProfile {
  double model_load_s = 0;      // loading the model, and hashing its files for its identity
  double setup_s = 0;           // reading the sequence, opening the map, storing its frames
  double hashing_s = 0;         // the SHA-256 of every image, which the map records
  double label_encoding_s = 0;  // the object labels and the room vocabulary (a new map only)
  double decode_s = 0;          // prefetch thread: JPEG / PNG decoding
  double preprocess_s = 0;      // prefetch thread: resize, crop, normalise
  double local_features_s = 0;  // prefetch thread: ORB keypoints
  double encode_s = 0;          // the image encoder
  double describe_s = 0;        // label cosines, room proposals and their grounding
  double wait_s = 0;            // the encoder waiting for the prefetch thread
  double writing_s = 0;         // storing each batch in the map
  double total_s = 0;           // the whole build, model load included
  // The steady state: the batches, after model load and label encoding.
  int steady_frames = 0;        // frames described or given local features by the batches
  double steady_s = 0;
  double steady_images_per_s() const { return steady_s > 0 ? steady_frames / steady_s : 0; }
};

// ---- Printing text from files and servers -------------------------------------------------------

// Text from files and servers on its way to a terminal: the one escaping function of fmloc. Every
// room, label, image name, model name or error message the command line prints from a map, a
// sequence, a label file or a server goes through it, so that no escape sequence acts on the
// user's terminal and no line break forges a line of output.
//
// The text with control characters written as \xNN: C0 (newlines too, \x0a), DEL, and C1 (so the
// ESC of a terminal escape sequence, and its 8-bit form U+009B), and invalid UTF-8 replaced by
// U+FFFD. Valid UTF-8 text without control characters comes back unchanged; the result is
// printable's own fixed point (a backslash is left as it is).
FMLOC_API std::string printable(std::string_view text);

// ---- Reading and writing files ------------------------------------------------------------------

// Whole-file reads and crash-safe writes, the way fmloc reads and writes its files: write to a
// temporary beside the target, fsync, rename, so that an interrupted run never leaves a
// half-written output that looks complete. Programs that write files beside fmloc's may use them.
//
// What read_file reads at most, by kind of file. Tables (poses.csv, TUM files, results, score
// and pair CSVs) and images get the default; the small files get the small cap: model configs,
// vocab.json and merges.txt, label and landmark lists, TOML configs, hub refs (CLIP's vocab.json
// is 0.9 MB, merges.txt 0.5 MB).
inline constexpr std::uint64_t kMaxReadFileBytes = std::uint64_t{1} << 30;    // 1 GiB
inline constexpr std::uint64_t kMaxSmallFileBytes = std::uint64_t{16} << 20;  // 16 MiB

// The whole file. It is opened once (following symlinks, never blocking: a FIFO is opened
// O_NONBLOCK) and must be a regular file by fstat of the opened descriptor: a folder, a FIFO, a
// device (a symlink to /dev/zero) or a socket is refused, and so is a file of more than max_bytes
// (or that grows past it while read). Throws fmloc::Error naming the file. A command-line config
// file (--config) is read with read_file(file, kMaxSmallFileBytes) and then parsed from memory.
FMLOC_API std::string read_file(const std::filesystem::path& path, std::uint64_t max_bytes = kMaxReadFileBytes);
FMLOC_API void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);
// The same for a file made of several pieces, written one after another without joining them.
FMLOC_API void write_file_atomic(const std::filesystem::path& path, std::initializer_list<std::string_view> pieces);

}  // namespace fmloc
