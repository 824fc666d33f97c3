#include "io/ini.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "fmloc/core.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {


// configparser's MAX_INTERPOLATION_DEPTH, and caps of our own: references expanded per value (a
// hostile file could make them grow exponentially), and the length of an interpolated value.
constexpr int kMaxDepth = 10, kMaxExpansions = 1000;
constexpr std::size_t kMaxValueBytes = 1 << 20;

}  // namespace

std::string ascii_lower(std::string_view text) {
  std::string out(text);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

IniFile IniFile::read(const std::filesystem::path& file) {
  return IniFile(read_file(file, kMaxSmallFileBytes), file.string());
}

IniFile::IniFile(std::string_view text, std::string source) : source_(std::move(source)) {
  Section* section = nullptr;
  std::string* value = nullptr;  // the option that continuation lines extend
  std::size_t indent = 0;        // the indentation of that option's line
  std::size_t blank_lines = 0;   // blank lines inside a value, kept only if a continuation follows
  for (std::size_t begin = 0, number = 1; begin < text.size(); ++number) {
    // Universal newlines, as Python reads a text file.
    std::size_t end = text.find_first_of("\r\n", begin);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(begin, end - begin);
    begin = end + (text.substr(end, 2) == "\r\n" ? 2 : 1);
    const auto fail = [&](const std::string& problem) {
      throw Error(fmt::format("{}: line {}: {}", source_, number, problem));
    };
    const std::string_view stripped = trimmed(line);
    if (stripped.starts_with('#') || stripped.starts_with(';')) continue;
    if (stripped.empty()) {
      ++blank_lines;
      continue;
    }
    const std::size_t line_indent = line.find_first_not_of(kAsciiWhitespace);
    if (value != nullptr && line_indent > indent) {
      value->append(blank_lines + 1, '\n').append(stripped);
      blank_lines = 0;
      continue;
    }
    value = nullptr;
    blank_lines = 0;
    indent = line_indent;
    if (stripped.starts_with('[') && stripped.find(']', 2) != std::string_view::npos) {
      const std::string name(stripped.substr(1, stripped.rfind(']') - 1));
      if (name == defaults_.name) {
        section = &defaults_;
        continue;
      }
      if (has_section(name)) fail(fmt::format("section [{}] is repeated", printable(name)));
      section = &sections_.emplace_back(Section{name, {}});
      continue;
    }
    if (section == nullptr) fail("a key before the first [section]");
    const std::size_t delimiter = stripped.find_first_of("=:");
    if (delimiter == std::string_view::npos) fail(fmt::format("'{}' is neither a [section] nor key = value", printable(stripped)));
    const std::string key = ascii_lower(trimmed(stripped.substr(0, delimiter)));
    if (key.empty()) fail("a value without a key");
    const auto [it, fresh] = section->values.try_emplace(key, trimmed(stripped.substr(delimiter + 1)));
    if (!fresh) fail(fmt::format("key '{}' is repeated in [{}]", printable(key), printable(section->name)));
    value = &it->second;
  }
}

std::vector<std::string> IniFile::sections() const {
  std::vector<std::string> names;
  for (const Section& s : sections_) names.push_back(s.name);
  return names;
}

bool IniFile::has_section(std::string_view name) const {
  return std::ranges::any_of(sections_, [&](const Section& s) { return s.name == name; });
}

std::vector<std::string> IniFile::keys(std::string_view name) const {
  std::vector<std::string> keys;
  const auto it = std::ranges::find_if(sections_, [&](const Section& s) { return s.name == name; });
  if (it == sections_.end()) return keys;
  for (const Section* s : {&*it, &defaults_})
    for (const auto& [key, value] : s->values) keys.push_back(key);
  std::ranges::sort(keys);
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

const std::string* IniFile::raw(const Section& section, std::string_view key) const {
  for (const Section* s : {&section, &defaults_})
    if (const auto it = s->values.find(ascii_lower(key)); it != s->values.end()) return &it->second;
  return nullptr;
}

std::optional<std::string> IniFile::get(std::string_view section, std::string_view key) const {
  const auto it = std::ranges::find_if(sections_, [&](const Section& s) { return s.name == section; });
  if (it == sections_.end()) return std::nullopt;
  const std::string* value = raw(*it, key);
  if (value == nullptr) return std::nullopt;
  int expansions = 0;
  return interpolate(*it, key, *value, 1, expansions);
}

// configparser's BasicInterpolation: %% is a %, %(name)s the value of name in the same section.
std::string IniFile::interpolate(const Section& section, std::string_view key, const std::string& value,
                                 int depth, int& expansions) const {
  const auto fail = [&](const std::string& problem) {
    throw Error(fmt::format("{}: [{}] {}: {}", source_, printable(section.name), printable(key), problem));
  };
  if (depth > kMaxDepth) fail(fmt::format("interpolation deeper than {} levels", kMaxDepth));
  std::string out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (value[i] != '%') {
      out += value[i];
    } else if (value.compare(i, 2, "%%") == 0) {
      out += '%';
      ++i;
    } else if (value.compare(i, 2, "%(") == 0) {
      const std::size_t close = value.find(")s", i + 2);
      if (close == std::string::npos) fail("a '%(' without ')s'");
      const std::string name = ascii_lower(value.substr(i + 2, close - i - 2));
      const std::string* referred = raw(section, name);
      if (referred == nullptr) fail(fmt::format("%({})s names no key", printable(name)));
      if (++expansions > kMaxExpansions) fail(fmt::format("more than {} interpolations", kMaxExpansions));
      // As configparser: only a value with a % is interpolated again; errors name the key asked for.
      out += referred->find('%') == std::string::npos ? *referred
                                                      : interpolate(section, key, *referred, depth + 1, expansions);
      if (out.size() > kMaxValueBytes) fail("an interpolated value of more than 1 MiB");
      i = close + 1;
    } else {
      fail("'%' must be followed by '%' or '(' (write %% for a %)");
    }
  }
  return out;
}

}  // namespace fmloc
