#pragma once
// How a landmark list filters the object labels of descriptors (fmloc localize --landmark-rule and
// --landmark-empty). The landmark study removes labels by the same rule, so that what it measures
// for a label is what filtering without that label does.
#include <string_view>

namespace fmloc {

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
std::string_view landmark_rule_name(LandmarkRule rule);
// Throws fmloc::Error for any other name.
LandmarkRule parse_landmark_rule(std::string_view name);
// "fallback", "room", "unknown".
std::string_view landmark_empty_name(LandmarkEmpty empty);
// Throws fmloc::Error for any other name.
LandmarkEmpty parse_landmark_empty(std::string_view name);

}  // namespace fmloc
