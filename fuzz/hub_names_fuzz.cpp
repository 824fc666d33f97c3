// The hub's names and headers (hub/hub_names.hpp) and URLs (io/url.hpp): the input is one text, a
// repository id, revision, ETag, header value, URL or Location. What the checks accept must be
// safe to use as a path; what the parsers accept must read back the same.
#include <algorithm>
#include <filesystem>
#include <string>

#include "fuzz_support.hpp"
#include "hub/hub_names.hpp"
#include "io/url.hpp"

namespace {

namespace fs = std::filesystem;
using namespace fmloc;

bool stays_inside(const fs::path& root, const std::string& relative) {
  const fs::path joined = (root / relative).lexically_normal();
  const fs::path rest = joined.lexically_relative(root);
  return !rest.empty() && *rest.begin() != ".." && !rest.is_absolute();
}

std::string percent_decode(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

void check_url(const Url& url) {
  FUZZ_CHECK(url.scheme == "http" || url.scheme == "https");
  FUZZ_CHECK(!url.host.empty() && url.host.find_first_of("/?#@ ") == std::string::npos);
  FUZZ_CHECK(!url.port || (*url.port >= 1 && *url.port <= 65535));
  const Url again = parse_url(url.str());
  FUZZ_CHECK(again.scheme == url.scheme && again.host == url.host && again.port == url.port &&
             again.path == url.path && again.query == url.query);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(fuzz::as_text(data, size));
  const fs::path root = "/cache/models--org--name";
  if (hub::is_valid_repo_id(text)) {
    FUZZ_CHECK(text.find("..") == std::string::npos && std::count(text.begin(), text.end(), '/') <= 1);
    FUZZ_CHECK(stays_inside(root, text));
  }
  if (hub::is_safe_relative_path(text)) FUZZ_CHECK(stays_inside(root / "refs", text));
  if (hub::is_safe_name(text)) FUZZ_CHECK(text.find('/') == std::string::npos && stays_inside(root / "blobs", text));
  const std::string encoded = hub::percent_encode(text);
  FUZZ_CHECK(encoded.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_.~%") ==
             std::string::npos);
  FUZZ_CHECK(percent_decode(encoded) == text);
  const std::string etag = hub::unquote_etag(text);
  FUZZ_CHECK(etag.size() <= text.size());
  if (hub::is_hex(etag, 40) || hub::is_hex(etag, 64)) FUZZ_CHECK(hub::is_safe_name(hub::lower(etag)));
  if (const auto value = hub::parse_u64(text)) {
    FUZZ_CHECK(!text.empty() && text.find_first_not_of("0123456789") == std::string::npos);
    FUZZ_CHECK(std::stoull(text) == *value);
  }
  // One short line: 40 bytes at most, each escaped as \xNN at most, then "..."; no control character.
  const std::string shown = hub::short_printable(text);
  FUZZ_CHECK(shown.size() <= 4 * 40 + 3);
  for (const char c : shown) FUZZ_CHECK(static_cast<unsigned char>(c) >= 0x20 && c != 0x7f);
  hub::range_start(text);
  return fuzz::run([&] {
    fuzz::run([&] { check_url(parse_url(text)); });
    for (const char* base : {"https://huggingface.co/org/name/resolve/main/config.json", "http://[::1]:8080"})
      check_url(resolve_location(parse_url(base), text));
  });
}
