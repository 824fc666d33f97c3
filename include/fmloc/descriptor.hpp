#pragma once
// The paper's descriptor of a frame: the prompts and sizes it is made with (the defaults of every
// option that takes one, and of what a map records), and how a landmark list filters its object
// labels (fmloc localize --landmark-rule and --landmark-empty). The landmark study (landmarks.hpp)
// removes labels by the same rule, so that what it measures for a label is what filtering without
// that label does.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "fmloc/export.hpp"

namespace fmloc {

// CLIP's prompt for object and room labels: "{}" is the label.
inline constexpr std::string_view kDefaultPrompt = "a photo of a {}";
// What the room proposer is asked, filled literally: {l1} ... {l9} are the image's best object
// labels, best first, and {objects} all of its top-k joined by ", ".
inline constexpr std::string_view kDefaultRoomPrompt =
    "I think I see a {l1}, {l2}, {l3}, {l4}, {l5} here. Therefore, this place is most probably a ";
// The objects of a descriptor: its top-k labels.
inline constexpr int kDefaultTopK = 5;
// The room threshold θ of eq. 4: room embeddings less similar than this add nothing.
inline constexpr double kDefaultRoomThreshold = 0.75;

// ---- The landmark filter ------------------------------------------------------------------------

enum class LandmarkRule {
  // The paper's filter: each top-k over every label keeps only its landmarks, scores unchanged;
  // nothing moves up in place of a dropped label.
  Intersect,
  // The label list is the landmarks: the softmax and the top-k run over them alone, so the next
  // landmark moves up. Room labels stay those chosen over the full list.
  Restrict,
};

// What a descriptor that the filter leaves without any object becomes.
enum class LandmarkEmpty {
  Fallback,  // the unfiltered descriptor: the top-k over every label
  Room,      // it stays empty: it matches on the room term alone
  Unknown,   // a query is reported unknown; a reference matches on its room term alone
};

// "intersect", "restrict".
FMLOC_API std::string_view landmark_rule_name(LandmarkRule rule);
// Throws fmloc::Error for any other name.
FMLOC_API LandmarkRule parse_landmark_rule(std::string_view name);
// "fallback", "room", "unknown".
FMLOC_API std::string_view landmark_empty_name(LandmarkEmpty empty);
// Throws fmloc::Error for any other name.
FMLOC_API LandmarkEmpty parse_landmark_empty(std::string_view name);

// ---- Landmark files -----------------------------------------------------------------------------

// A label file (one label per line, # comments) whose header line "# landmark-rule: intersect"
// (or restrict) records the rule the landmarks were learned with; a file without one (written by
// an earlier fmloc) means intersect. Any label reads back as written: when one would not as it is
// (empty, whitespace at an end, a line break, a leading '#'), the file has the line
// "# labels escaped: \\ is a backslash, \xHH the byte HH, \e alone an empty label" before the
// labels, and every label after it is escaped so; a reader that predates it took that line for a
// comment. Files without that line read as they always did.
struct FMLOC_API LandmarkFile {
  std::vector<std::string> landmarks;
  LandmarkRule rule = LandmarkRule::Intersect;
};
// Throws fmloc::Error naming the file and line for a bad label list or rule line.
FMLOC_API LandmarkFile read_landmark_file(const std::filesystem::path& file);
// Writes (atomically) the comment lines (each prefixed "# "), the rule line and the landmarks.
FMLOC_API void write_landmark_file(const std::filesystem::path& file, const LandmarkFile& landmarks,
                         const std::vector<std::string>& comments = {});

}  // namespace fmloc
