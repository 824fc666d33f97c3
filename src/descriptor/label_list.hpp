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
// After the line kEscapedLabelsLine the labels are escaped (see label_lines), which the reader
// undoes. Reads at most kMaxSmallFileBytes.
std::vector<std::string> read_label_file(const std::filesystem::path& path);
// The text without the whitespace (" \t\r\n\f\v") at either end, as label files are read.
std::string_view trim_label_space(std::string_view text);
// The same for a file's text; `source` names it in errors.
std::vector<std::string> parse_label_lines(std::string_view text, const std::string& source);

// The line after which a label file's labels are escaped: "\\" is a backslash, "\xHH" the byte
// HH (hex), and a line that is "\e" alone the empty label. A reader before it took the line for a
// comment.
inline constexpr std::string_view kEscapedLabelsLine =
    "# labels escaped: \\\\ is a backslash, \\xHH the byte HH, \\e alone an empty label";
// The lines (each ending in '\n') from which parse_label_lines reads back exactly `labels`: the
// labels as they are, one per line, when every one reads back as itself (none empty, none with
// surrounding whitespace or a line break, none starting with '#'), so that such files stay what
// earlier fmloc wrote; else kEscapedLabelsLine and every label escaped: whitespace at either end,
// a leading '#', control characters and backslashes as \xHH or \\.
std::string label_lines(const std::vector<std::string>& labels);

// base followed by extra; a label of extra already in base is an error naming extra's source.
std::vector<std::string> extend_labels(std::vector<std::string> base, const std::vector<std::string>& extra,
                                       const std::string& extra_source);

// The CLIP prompt for a label: every "{}" of the template replaced by it ("a photo of a {}").
// A template without "{}" is an error.
std::string fill_prompt(std::string_view prompt_template, std::string_view label);

}  // namespace fmloc
