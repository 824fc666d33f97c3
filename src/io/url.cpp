#include "io/url.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "fmloc/core.hpp"

namespace fmloc {
namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

}  // namespace

std::string Url::origin() const { return scheme + "://" + host + (port ? fmt::format(":{}", *port) : ""); }

std::string Url::target() const { return (path.empty() ? "/" : path) + (query.empty() ? "" : "?" + query); }

std::string Url::str() const { return origin() + path + (query.empty() ? "" : "?" + query); }

Url parse_url(std::string_view text) {
  const auto fail = [&](std::string_view why) { return Error(fmt::format("URL \"{}\": {}", text, why)); };
  Url url;
  const std::size_t scheme_end = text.find("://");
  url.scheme = scheme_end == std::string_view::npos ? "" : std::string(text.substr(0, scheme_end));
  if (url.scheme != "http" && url.scheme != "https") throw fail("not an http or https URL");
  std::string_view rest = text.substr(scheme_end + 3);
  rest = rest.substr(0, rest.find('#'));
  const std::size_t authority_end = rest.find_first_of("/?");
  std::string_view authority = rest.substr(0, authority_end);
  std::string_view path_query = authority_end == std::string_view::npos ? "" : rest.substr(authority_end);
  const std::size_t question = path_query.find('?');
  url.path = std::string(path_query.substr(0, question));
  if (question != std::string_view::npos) url.query = std::string(path_query.substr(question + 1));

  std::string_view host = authority;
  std::optional<std::string_view> port;
  if (authority.starts_with('[')) {
    const std::size_t close = authority.find(']');
    if (close == std::string_view::npos) throw fail("an IPv6 address without its ']'");
    host = authority.substr(0, close + 1);
    const std::string_view after = authority.substr(close + 1);
    if (!after.empty() && after[0] != ':') throw fail("text after the IPv6 address");
    if (!after.empty()) port = after.substr(1);
  } else if (const std::size_t colon = authority.find(':'); colon != std::string_view::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  if (host.empty()) throw fail("no host");
  if (host.find_first_of(" @\\") != std::string_view::npos ||
      std::any_of(host.begin(), host.end(), [](unsigned char c) { return c < 0x21 || c == 0x7f; }))
    throw fail("not a host name");
  url.host = std::string(host);
  if (port) {
    if (port->empty() || port->size() > 5 || !std::all_of(port->begin(), port->end(), is_digit))
      throw fail("not a port number");
    const int number = std::stoi(std::string(*port));
    if (number < 1 || number > 65535) throw fail("a port out of range");
    url.port = number;
  }
  if (std::any_of(path_query.begin(), path_query.end(), [](unsigned char c) { return c < 0x21 || c == 0x7f; }))
    throw fail("spaces or control characters in the path");
  return url;
}

Url resolve_location(const Url& base, std::string_view location) {
  if (location.starts_with("http://") || location.starts_with("https://")) return parse_url(location);
  if (location.starts_with("//")) return parse_url(base.scheme + ":" + std::string(location));
  if (location.starts_with("/")) return parse_url(base.origin() + std::string(location));
  const std::string directory = base.path.substr(0, base.path.rfind('/') + 1);
  return parse_url(base.origin() + (directory.empty() ? "/" : directory) + std::string(location));
}

}  // namespace fmloc
