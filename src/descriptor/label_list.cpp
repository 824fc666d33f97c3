#include "descriptor/label_list.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <unordered_map>

#include "fmloc/core.hpp"

namespace fmloc {

std::string_view trim_label_space(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n\f\v");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n\f\v");
  return s.substr(first, last - first + 1);
}

std::vector<std::string> read_label_file(const std::filesystem::path& path) {
  return parse_label_lines(read_file(path, kMaxSmallFileBytes), path.string());
}

namespace {

constexpr std::string_view kEmptyLabel = "\\e";

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// A label line after kEscapedLabelsLine, unescaped; nullopt names no escape that label_lines writes.
std::optional<std::string> unescape_label(std::string_view line) {
  if (line == kEmptyLabel) return std::string();
  std::string label;
  for (std::size_t i = 0; i < line.size(); ++i) {
    if (line[i] != '\\') {
      label += line[i];
    } else if (i + 1 < line.size() && line[i + 1] == '\\') {
      label += '\\';
      ++i;
    } else if (i + 3 < line.size() && line[i + 1] == 'x' && hex_digit(line[i + 2]) >= 0 && hex_digit(line[i + 3]) >= 0) {
      label += static_cast<char>(hex_digit(line[i + 2]) * 16 + hex_digit(line[i + 3]));
      i += 3;
    } else {
      return std::nullopt;
    }
  }
  return label;
}

bool reads_back_raw(const std::string& label) {
  return !label.empty() && trim_label_space(label) == label && label.front() != '#' && label.find('\n') == std::string::npos &&
         !label.starts_with("\xEF\xBB\xBF");
}

std::string escape_label(const std::string& label) {
  if (label.empty()) return std::string(kEmptyLabel);
  std::string line;
  for (std::size_t i = 0; i < label.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(label[i]);
    const bool at_an_end = i == 0 || i + 1 == label.size();
    if (c == '\\') {
      line += "\\\\";
    } else if (c < 0x20 || c == 0x7F || (c == ' ' && at_an_end) || (c == '#' && i == 0)) {
      line += fmt::format("\\x{:02x}", c);
    } else {
      line += static_cast<char>(c);
    }
  }
  return line;
}

}  // namespace

std::vector<std::string> parse_label_lines(std::string_view text, const std::string& source) {
  std::vector<std::string> labels;
  std::unordered_map<std::string, int> first_line;
  int line_number = 0;
  bool escaped = false;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    ++line_number;
    std::string_view line = trim_label_space(text.substr(start, end - start));
    if (line_number == 1 && line.starts_with("\xEF\xBB\xBF")) line = trim_label_space(line.substr(3));  // UTF-8 BOM
    start = end + 1;
    if (line == kEscapedLabelsLine) escaped = true;
    if (line.empty() || line.front() == '#') continue;
    std::string label(line);
    if (escaped) {
      std::optional<std::string> unescaped = unescape_label(line);
      if (!unescaped)
        throw Error(source + ":" + std::to_string(line_number) + ": '" + label +
                    "' has a backslash that is not \\\\, \\xHH or a lone \\e (the labels of this file are escaped)");
      label = std::move(*unescaped);
    }
    const auto [it, inserted] = first_line.emplace(label, line_number);
    if (!inserted)
      throw Error(source + ":" + std::to_string(line_number) + ": duplicate label '" + label + "' (first on line " +
                  std::to_string(it->second) + ")");
    labels.push_back(std::move(label));
  }
  if (labels.empty()) throw Error(source + ": no labels (one label per line; # starts a comment)");
  return labels;
}

std::string label_lines(const std::vector<std::string>& labels) {
  std::string text;
  if (std::ranges::all_of(labels, reads_back_raw)) {
    for (const std::string& label : labels) text += label + '\n';
    return text;
  }
  text = std::string(kEscapedLabelsLine) + '\n';
  for (const std::string& label : labels) text += escape_label(label) + '\n';
  return text;
}

std::vector<std::string> extend_labels(std::vector<std::string> base, const std::vector<std::string>& extra,
                                       const std::string& extra_source) {
  std::unordered_map<std::string_view, bool> present;
  for (const auto& label : base) present.emplace(label, true);
  for (const auto& label : extra) {
    if (trim_label_space(label).empty()) throw Error(extra_source + ": empty label");
    if (present.count(label)) throw Error(extra_source + ": label '" + label + "' is already in the label list");
  }
  base.insert(base.end(), extra.begin(), extra.end());
  return base;
}

std::string fill_prompt(std::string_view prompt_template, std::string_view label) {
  if (prompt_template.find("{}") == std::string_view::npos)
    throw Error("prompt template '" + std::string(prompt_template) + "' has no {} for the label");
  std::string prompt;
  for (std::size_t i = 0; i < prompt_template.size(); ++i) {
    if (prompt_template.compare(i, 2, "{}") == 0) {
      prompt += label;
      ++i;
    } else {
      prompt += prompt_template[i];
    }
  }
  return prompt;
}

}  // namespace fmloc
