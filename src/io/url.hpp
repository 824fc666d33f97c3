#pragma once
// fmloc's one URL parser, for every URL it is given (--llm-url, --embed-url, HF_ENDPOINT) or
// follows (the hub's redirects): http or https, a host, an optional port, a path and a query.
#include <optional>
#include <string>
#include <string_view>

namespace fmloc {

struct Url {
  std::string scheme;  // "http" or "https"
  std::string host;    // as written: "example.com", "127.0.0.1", "[::1]"
  std::optional<int> port;
  std::string path;   // "" or starting with '/', as written (percent-encoded where it was)
  std::string query;  // after '?', "" for none; the fragment is dropped

  std::string origin() const;  // "scheme://host[:port]": what a connection is opened to
  std::string target() const;  // the path ("/" when empty) and "?query": what a request asks for
  std::string str() const;     // origin() + path + "?query"
};

// Throws fmloc::Error ("URL \"...\": why") for anything but
// http[s]://host[:port][/path][?query][#fragment], with a host without spaces or '@' (no user
// part) and a port from 1 to 65535.
Url parse_url(std::string_view text);

// A Location header resolved against the URL it came from: absolute, scheme-relative,
// host-relative or path-relative.
Url resolve_location(const Url& base, std::string_view location);

}  // namespace fmloc
