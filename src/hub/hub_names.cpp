#include "hub/hub_names.hpp"

#include "io/text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <vector>

namespace fmloc::hub {

namespace {

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

}  // namespace

bool is_valid_repo_id(const std::string& id) {
  const std::size_t slash = id.find('/');
  std::vector<std::string> parts{id.substr(0, slash)};
  if (slash != std::string::npos) parts.push_back(id.substr(slash + 1));
  for (const std::string& p : parts) {
    if (p.empty() || p.size() > 96) return false;
    if (!std::all_of(p.begin(), p.end(),
                     [](unsigned char c) { return std::isalnum(c) || c == '-' || c == '_' || c == '.'; }))
      return false;
    if (p.front() == '-' || p.front() == '.' || p.back() == '-' || p.back() == '.') return false;
    if (p.find("--") != std::string::npos || p.find("..") != std::string::npos) return false;
  }
  return true;
}

bool is_safe_relative_path(const std::string& s) {
  if (s.empty() || s.front() == '/' || s.back() == '/') return false;
  if (std::any_of(s.begin(), s.end(), [](unsigned char c) { return c < 0x20 || c == '\\'; })) return false;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = s.find('/', start);
    const std::string part = s.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    if (end == std::string::npos) return true;
    start = end + 1;
  }
}

bool is_safe_name(const std::string& s) {
  return !s.empty() && s != "." && s != ".." && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
}

bool is_hex(const std::string& s, std::size_t length) {
  return s.size() == length && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isxdigit(c); });
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string unquote_etag(std::string etag) {
  if (starts_with(etag, "W/")) etag.erase(0, 2);
  if (etag.size() >= 2 && etag.front() == '"' && etag.back() == '"') etag = etag.substr(1, etag.size() - 2);
  return etag;
}

std::string percent_encode(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~')
      out += static_cast<char>(c);
    else
      out += fmt::format("%{:02X}", c);
  }
  return out;
}

std::optional<std::uint64_t> parse_u64(std::string_view text) {
  std::uint64_t value = 0;
  const char* end = text.data() + text.size();
  const auto [stop, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || stop != end) return std::nullopt;
  return value;
}

std::string short_printable(std::string_view text) {
  const std::string out = printable(text.substr(0, 40));
  return text.size() > 40 ? out + "..." : out;
}

std::optional<std::uint64_t> range_start(const std::string& content_range) {
  if (!starts_with(content_range, "bytes ")) return std::nullopt;
  const std::size_t dash = content_range.find('-');
  if (dash == std::string::npos) return std::nullopt;
  return parse_u64(std::string_view(content_range).substr(6, dash - 6));
}

}  // namespace fmloc::hub
