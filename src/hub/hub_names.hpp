#pragma once
// What the hub and its users name (repository ids, revisions, commits, ETags) and what its answers
// carry in headers (sizes, Content-Range), checked and parsed without trusting either: pure
// functions, so that tests and the fuzzer (fuzz/) can call them directly.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace fmloc::hub {

// The hub's rules: NAME or ORG/NAME, each part of letters, digits, '-', '_' and '.', at most 96
// long, neither starting nor ending with '-' or '.', without "--" or "..".
bool is_valid_repo_id(const std::string& id);

// Revisions become paths under refs/ (and snapshots/ when the hub names no commit): "main",
// "v1.0" or "refs/pr/1", never one that climbs out.
bool is_safe_relative_path(const std::string& s);

// A commit or ETag used as one file name.
bool is_safe_name(const std::string& s);

bool is_hex(const std::string& s, std::size_t length);
std::string lower(std::string s);

// An ETag header's value without its weak prefix W/ and its quotes.
std::string unquote_etag(std::string etag);

// Every byte but letters, digits and -_.~ as %XX: one path segment of a URL.
std::string percent_encode(const std::string& s);

// A decimal number a server sent: digits only and within 64 bits (from_chars checks the range,
// where stoull would throw an exception that ends as "internal error").
std::optional<std::uint64_t> parse_u64(std::string_view text);

// A server's text for a message: one short line whatever it sent (its first 40 bytes, printable).
std::string short_printable(std::string_view text);

// START of a Content-Range header "bytes START-END/TOTAL"; nullopt for anything else.
std::optional<std::uint64_t> range_start(const std::string& content_range);

}  // namespace fmloc::hub
