// Landmark files (fmloc/descriptor.hpp): a label list with the rule line.
#include <fmt/format.h>

#include "descriptor/label_list.hpp"
#include "fmloc/core.hpp"
#include "fmloc/descriptor.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {

constexpr std::string_view kRuleLine = "# landmark-rule:";

}  // namespace

LandmarkFile read_landmark_file(const std::filesystem::path& file) {
  const std::string text = read_file(file, kMaxSmallFileBytes);
  LandmarkFile landmarks{parse_label_lines(text, file.string()), LandmarkRule::Intersect};
  int line_number = 0, rule_line = 0;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view line = trim_label_space(std::string_view(text).substr(start, end - start));
    start = end + 1;
    ++line_number;
    if (!line.starts_with(kRuleLine)) continue;
    if (rule_line) throw Error(fmt::format("{}:{}: a second landmark-rule line (the first is line {})", file.string(), line_number, rule_line));
    rule_line = line_number;
    try {
      landmarks.rule = parse_landmark_rule(trim_label_space(line.substr(kRuleLine.size())));
    } catch (const Error& e) {
      throw Error(fmt::format("{}:{}: {}", file.string(), line_number, e.what()));
    }
  }
  return landmarks;
}

void write_landmark_file(const std::filesystem::path& file, const LandmarkFile& landmarks,
                         const std::vector<std::string>& comments) {
  std::string text;
  for (const std::string& comment : comments) text += "# " + printable(comment) + '\n';
  text += fmt::format("{} {}\n", kRuleLine, landmark_rule_name(landmarks.rule));
  text += label_lines(landmarks.landmarks);
  write_file_atomic(file, text);
}

}  // namespace fmloc
