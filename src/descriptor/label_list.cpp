#include "descriptor/label_list.hpp"

#include <unordered_map>

#include "fmloc/error.hpp"
#include "fmloc/files.hpp"

namespace fmloc {
namespace {

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n\f\v");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n\f\v");
  return s.substr(first, last - first + 1);
}

}  // namespace

std::vector<std::string> read_label_file(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  std::vector<std::string> labels;
  std::unordered_map<std::string, int> first_line;
  int line_number = 0;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    ++line_number;
    std::string_view line = trim(std::string_view(text).substr(start, end - start));
    if (line_number == 1 && line.starts_with("\xEF\xBB\xBF")) line = trim(line.substr(3));  // UTF-8 BOM
    start = end + 1;
    if (line.empty() || line.front() == '#') continue;
    const auto [it, inserted] = first_line.emplace(std::string(line), line_number);
    if (!inserted)
      throw Error(path.string() + ":" + std::to_string(line_number) + ": duplicate label '" + std::string(line) +
                  "' (first on line " + std::to_string(it->second) + ")");
    labels.emplace_back(line);
  }
  if (labels.empty()) throw Error(path.string() + ": no labels (one label per line; # starts a comment)");
  return labels;
}

std::vector<std::string> extend_labels(std::vector<std::string> base, const std::vector<std::string>& extra,
                                       const std::string& extra_source) {
  std::unordered_map<std::string_view, bool> present;
  for (const auto& label : base) present.emplace(label, true);
  for (const auto& label : extra) {
    if (trim(label).empty()) throw Error(extra_source + ": empty label");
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
