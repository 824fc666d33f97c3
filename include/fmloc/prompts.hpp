#pragma once
// The paper's prompts, the defaults of every option that takes one.
#include <string_view>

namespace fmloc {

// CLIP's prompt for object and room labels: "{}" is the label.
inline constexpr std::string_view kDefaultPrompt = "a photo of a {}";
// What the room proposer is asked, filled literally: {l1} ... {l9} are the image's best object
// labels, best first, and {objects} all of its top-k joined by ", ".
inline constexpr std::string_view kDefaultRoomPrompt =
    "I think I see a {l1}, {l2}, {l3}, {l4}, {l5} here. Therefore, this place is most probably a ";

}  // namespace fmloc
