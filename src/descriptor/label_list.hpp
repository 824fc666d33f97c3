#pragma once
// Label lists: the object labels CLIP scores an image against (COCO's 80 plus the user's own) and
// the room vocabulary, read from plain text files with one label per line.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

// One label per line; blank lines and lines starting with '#' are skipped, surrounding whitespace
// is trimmed. A duplicate label or a file without labels is an error naming the file and line.
std::vector<std::string> read_label_file(const std::filesystem::path& path);

// base followed by extra; a label of extra already in base is an error naming extra's source.
std::vector<std::string> extend_labels(std::vector<std::string> base, const std::vector<std::string>& extra,
                                       const std::string& extra_source);

// The CLIP prompt for a label: every "{}" of the template replaced by it ("a photo of a {}").
// A template without "{}" is an error.
std::string fill_prompt(std::string_view prompt_template, std::string_view label);

}  // namespace fmloc
