#pragma once
// The paper's descriptor: its prompts and sizes, the defaults of every option that takes one and
// of what a map records.
#include <string_view>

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

}  // namespace fmloc
