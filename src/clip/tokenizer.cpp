#include "clip/tokenizer.hpp"

#define PCRE2_CODE_UNIT_WIDTH 8
#include <pcre2.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "clip/unicode_tables.hpp"
#include "fmloc/core.hpp"
#include "io/json.hpp"
#include "io/regular_file.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {

constexpr std::size_t kMergeCount = 48894;  // 49152 - 256 - 2, as simple_tokenizer.py slices them
constexpr std::string_view kStartOfText = "<|startoftext|>";
constexpr std::string_view kEndOfText = "<|endoftext|>";
constexpr std::string_view kEndOfWord = "</w>";
constexpr char32_t kReplacement = U'\uFFFD';

// ---- UTF-8 ----

std::u32string decode_utf8(std::string_view bytes) {
  std::u32string out;
  out.reserve(bytes.size());
  std::size_t i = 0;
  while (i < bytes.size()) {
    const auto lead = static_cast<unsigned char>(bytes[i]);
    if (lead < 0x80) {
      out += lead;
      ++i;
      continue;
    }
    std::size_t length = 0;
    char32_t code = 0;
    unsigned char low = 0x80, high = 0xBF;  // the range allowed for the next byte
    if (lead >= 0xC2 && lead <= 0xDF) {
      length = 2, code = lead & 0x1F;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      length = 3, code = lead & 0x0F;
      if (lead == 0xE0) low = 0xA0;   // overlong
      if (lead == 0xED) high = 0x9F;  // surrogates
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      length = 4, code = lead & 0x07;
      if (lead == 0xF0) low = 0x90;   // overlong
      if (lead == 0xF4) high = 0x8F;  // above U+10FFFF
    } else {
      out += kReplacement;
      ++i;
      continue;
    }
    std::size_t k = 1;
    for (; k < length && i + k < bytes.size(); ++k) {
      const auto next = static_cast<unsigned char>(bytes[i + k]);
      if (next < low || next > high) break;
      code = (code << 6) | (next & 0x3F);
      low = 0x80, high = 0xBF;
    }
    // An incomplete sequence is one maximal invalid subpart: one U+FFFD, as Python decodes it.
    out += k == length ? code : kReplacement;
    i += k;
  }
  return out;
}

void append_utf8(std::string& out, char32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

std::string encode_utf8(std::u32string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char32_t c : text) append_utf8(out, c);
  return out;
}

// ---- table lookups ----

bool contains(std::span<const char32_t> sorted, char32_t c) {
  return std::binary_search(sorted.begin(), sorted.end(), c);
}

bool in_ranges(std::span<const unicode::CodeRange> ranges, char32_t c) {
  auto it = std::upper_bound(ranges.begin(), ranges.end(), c,
                             [](char32_t x, const unicode::CodeRange& r) { return x < r.first; });
  return it != ranges.begin() && c <= std::prev(it)->last;
}

template <typename T, typename Key>
const T* find_sorted(std::span<const T> table, const Key& key, Key T::*field) {
  auto it = std::lower_bound(table.begin(), table.end(), key,
                             [field](const T& entry, const Key& k) { return entry.*field < k; });
  return it != table.end() && (*it).*field == key ? &*it : nullptr;
}

void append_codes(std::u32string& out, const char32_t (&codes)[2]) {
  out += codes[0];
  if (codes[1] != 0) out += codes[1];
}

// ---- html.unescape (Python 3.11) ----

// A numeric reference, resolved as html._replace_charref does. num is capped at 0x110000.
void append_numeric_charref(std::u32string& out, char32_t num) {
  if (auto* r = find_sorted(unicode::kInvalidCharRefs, num, &unicode::CharRefReplacement::code)) {
    out += r->replacement;
  } else if ((num >= 0xD800 && num <= 0xDFFF) || num > 0x10FFFF) {
    out += kReplacement;
  } else if (!contains(unicode::kInvalidCodepoints, num)) {
    out += num;
  }
}

const unicode::HtmlEntity* find_entity(std::string_view name) {
  return find_sorted(unicode::kHtmlEntities, name, &unicode::HtmlEntity::name);
}

// A named reference (the name includes its ';' if it has one): the whole name, else the longest
// prefix of at least two characters that is an entity (the legacy ones valid without ';').
void append_named_charref(std::u32string& out, std::u32string_view name) {
  // Entity names are ASCII, so only the leading ASCII part of name can match.
  std::string ascii;
  for (char32_t c : name) {
    if (c >= 0x80) break;
    ascii += static_cast<char>(c);
  }
  if (ascii.size() == name.size()) {
    if (auto* e = find_entity(ascii)) return append_codes(out, e->value);
  }
  for (std::size_t n = std::min(name.size() - 1, ascii.size()); n >= 2; --n) {
    if (auto* e = find_entity(std::string_view(ascii).substr(0, n))) {
      append_codes(out, e->value);
      out += name.substr(n);
      return;
    }
  }
  out += U'&';
  out += name;
}

int digit_value(char32_t c, int base) {
  if (c >= U'0' && c <= U'9') return static_cast<int>(c - U'0');
  if (base == 16 && c >= U'a' && c <= U'f') return static_cast<int>(c - U'a' + 10);
  if (base == 16 && c >= U'A' && c <= U'F') return static_cast<int>(c - U'A' + 10);
  return -1;
}

// Python's html.unescape: every match of &(#[0-9]+;?|#[xX][0-9a-fA-F]+;?|[^\t\n\f <&#;]{1,32};?)
// is replaced, left to right; an '&' that starts no match stays.
std::u32string html_unescape(std::u32string_view s) {
  std::u32string out;
  out.reserve(s.size());
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] != U'&') {
      out += s[i++];
      continue;
    }
    std::size_t start = i + 1, end = start;
    if (start < s.size() && s[start] == U'#') {
      const bool hex = start + 1 < s.size() && (s[start + 1] == U'x' || s[start + 1] == U'X');
      const int base = hex ? 16 : 10;
      end = start + (hex ? 2 : 1);
      const std::size_t digits = end;
      char32_t num = 0;
      for (; end < s.size() && digit_value(s[end], base) >= 0; ++end) {
        num = std::min<char32_t>(num * base + digit_value(s[end], base), 0x110000);
      }
      if (end == digits) {
        out += s[i++];
        continue;
      }
      if (end < s.size() && s[end] == U';') ++end;
      append_numeric_charref(out, num);
    } else {
      constexpr std::u32string_view kStops = U"\t\n\f <&#;";
      while (end < s.size() && end - start < 32 && kStops.find(s[end]) == kStops.npos) ++end;
      if (end == start) {
        out += s[i++];
        continue;
      }
      if (end < s.size() && s[end] == U';') ++end;
      append_named_charref(out, s.substr(start, end - start));
    }
    i = end;
  }
  return out;
}

// ---- whitespace and case ----

// str.strip(): str.isspace() characters at either end.
std::u32string_view strip(std::u32string_view s) {
  while (!s.empty() && contains(unicode::kPythonSpace, s.front())) s.remove_prefix(1);
  while (!s.empty() && contains(unicode::kPythonSpace, s.back())) s.remove_suffix(1);
  return s;
}

// regex.sub(r'\s+', ' ', s) with the `regex` module's \s (Unicode White_Space).
std::u32string collapse_whitespace(std::u32string_view s) {
  std::u32string out;
  out.reserve(s.size());
  bool in_run = false;
  for (char32_t c : s) {
    const bool space = contains(unicode::kWhiteSpace, c);
    if (!space) {
      out += c;
    } else if (!in_run) {
      out += U' ';
    }
    in_run = space;
  }
  return out;
}

// Python's final-sigma rule: a cased letter before (skipping case-ignorable ones), none after.
bool is_final_sigma(std::u32string_view s, std::size_t i) {
  std::size_t j = i;
  while (j > 0 && in_ranges(unicode::kCaseIgnorable, s[j - 1])) --j;
  if (j == 0 || !in_ranges(unicode::kCased, s[j - 1])) return false;
  j = i + 1;
  while (j < s.size() && in_ranges(unicode::kCaseIgnorable, s[j])) ++j;
  return j == s.size() || !in_ranges(unicode::kCased, s[j]);
}

// str.lower(): full lowercase mappings ('İ' -> "i̇") and the context-dependent final sigma.
std::u32string lowercase(std::u32string_view s) {
  std::u32string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char32_t c = s[i];
    if (c == U'Σ') {
      out += is_final_sigma(s, i) ? U'ς' : U'σ';
    } else if (auto* m = find_sorted(unicode::kLowerCase, c, &unicode::LowerCase::code)) {
      append_codes(out, m->lower);
    } else {
      out += c;
    }
  }
  return out;
}

// ---- the pre-tokenizer regex ----

// CLIP's pattern, as Python's `regex` module runs it. \s is spelled as a space: after whitespace
// collapsing no other White_Space character is left, and PCRE2's \s also matches U+180E, which
// `regex` does not. U+0345 (combining ypogegrammeni) is left out of the last class: with IGNORECASE
// `regex` matches it with none of the classes, so findall drops it.
constexpr std::string_view kPretokenPattern =
    R"(<\|startoftext\|>|<\|endoftext\|>|'s|'t|'re|'ve|'m|'ll|'d|[\p{L}]+|[\p{N}]|[^ \p{L}\p{N}\x{345}]+)";

using Pcre2Code = std::unique_ptr<pcre2_code, decltype(&pcre2_code_free)>;
using Pcre2MatchData = std::unique_ptr<pcre2_match_data, decltype(&pcre2_match_data_free)>;

Pcre2Code compile_pretoken_pattern() {
  int error = 0;
  PCRE2_SIZE offset = 0;
  Pcre2Code code(pcre2_compile(reinterpret_cast<PCRE2_SPTR>(kPretokenPattern.data()), kPretokenPattern.size(),
                               PCRE2_UTF | PCRE2_UCP | PCRE2_CASELESS, &error, &offset, nullptr),
                 &pcre2_code_free);
  if (!code) throw std::logic_error("PCRE2 cannot compile the CLIP pre-tokenizer pattern");
  pcre2_jit_compile(code.get(), PCRE2_JIT_COMPLETE);  // without JIT, matching is interpreted
  return code;
}

// Compiled once; PCRE2 code is read-only while matching, so threads share it.
const pcre2_code* pretoken_pattern() {
  static const Pcre2Code code = compile_pretoken_pattern();
  return code.get();
}

// ---- vocabulary files ----

// Throws if zlib has recorded an error on file.
void check_gzip(gzFile file, const std::filesystem::path& path) {
  int status = Z_OK;
  std::string_view message = gzerror(file, &status);
  if (status == Z_OK) return;
  const std::string prefix = path.string() + ": ";  // zlib starts its message with the path
  if (message.starts_with(prefix)) message.remove_prefix(prefix.size());
  const char* what = status == Z_ERRNO ? ": cannot read: " : ": bad gzip data: ";
  throw Error(path.string() + what + std::string(message));
}

// The start of a gzip file, enough to hold its first line_count lines: CLIP only uses the first
// 48895 of its 262146 lines, so the rest is never decompressed.
std::string read_gzip_head(const std::filesystem::path& path, std::size_t line_count) {
  std::uint64_t size = 0;
  const int fd = open_regular_file(path, size);  // gzopen would block on a FIFO
  std::unique_ptr<gzFile_s, decltype(&gzclose)> file(gzdopen(fd, "rb"), &gzclose);
  if (!file) {
    ::close(fd);
    throw Error(path.string() + ": cannot open: " + std::strerror(errno));
  }
  const bool plain = gzdirect(file.get());  // reads the header
  check_gzip(file.get(), path);
  if (plain) throw Error(path.string() + ": not a gzip file");
  std::string text;
  std::size_t lines = 0;
  std::vector<char> buffer(1 << 16);
  while (lines < line_count) {
    const int n = gzread(file.get(), buffer.data(), static_cast<unsigned>(buffer.size()));
    check_gzip(file.get(), path);  // also a stream cut short, which gzread reports as its end
    if (n <= 0) break;
    lines += static_cast<std::size_t>(std::count(buffer.begin(), buffer.begin() + n, '\n'));
    text.append(buffer.data(), static_cast<std::size_t>(n));
    if (text.size() > kMaxSmallFileBytes)  // a gzip bomb without line ends
      throw Error(path.string() + ": more than " + byte_count_text(kMaxSmallFileBytes) +
                  " decompressed before line " + std::to_string(line_count));
  }
  return text;
}

// The first max_lines lines of text, split on '\n' as Python's str.split('\n') does.
std::vector<std::string_view> split_lines(std::string_view text, std::size_t max_lines) {
  std::vector<std::string_view> lines;
  while (lines.size() < max_lines) {
    const std::size_t end = text.find('\n');
    lines.push_back(text.substr(0, end));
    if (end == text.npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

// The ASCII characters that str.split() and str.strip() treat as whitespace. No CLIP token
// contains a whitespace character, so the non-ASCII ones cannot occur in a valid file.
constexpr std::string_view kAsciiSpace = " \t\n\v\f\r\x1c\x1d\x1e\x1f";

std::string_view strip_ascii_space(std::string_view s) {
  const std::size_t begin = s.find_first_not_of(kAsciiSpace);
  if (begin == s.npos) return {};
  return s.substr(begin, s.find_last_not_of(kAsciiSpace) + 1 - begin);
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  for (std::size_t pos = line.find_first_not_of(kAsciiSpace); pos != line.npos;
       pos = line.find_first_not_of(kAsciiSpace, pos)) {
    const std::size_t end = std::min(line.find_first_of(kAsciiSpace, pos), line.size());
    fields.push_back(line.substr(pos, end - pos));
    pos = end;
  }
  return fields;
}

// bytes_to_unicode() from simple_tokenizer.py: each byte's printable stand-in, in its vocab order.
std::vector<std::pair<unsigned char, std::string>> bytes_to_unicode() {
  std::vector<std::pair<unsigned char, std::string>> table;
  auto printable = [](int b) { return (b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) || b >= 0xAE; };
  for (int b = 0; b < 256; ++b) {
    if (printable(b)) table.emplace_back(b, encode_utf8(std::u32string(1, static_cast<char32_t>(b))));
  }
  char32_t next = 256;
  for (int b = 0; b < 256; ++b) {
    if (!printable(b)) table.emplace_back(b, encode_utf8(std::u32string(1, next++)));
  }
  return table;
}

std::uint64_t pair_key(std::int32_t left, std::int32_t right) {
  return std::uint64_t{static_cast<std::uint32_t>(left)} << 32 | static_cast<std::uint32_t>(right);
}

std::string in_quotes(std::string_view s) { return "\"" + std::string(s) + "\""; }

using MergePair = std::pair<std::string_view, std::string_view>;

// Lines 1..kMergeCount (0-based) as merge pairs, each exactly two fields.
std::vector<MergePair> parse_merges(std::span<const std::string_view> lines,
                                    const std::filesystem::path& path) {
  if (lines.size() < 1 + kMergeCount) {
    throw Error(path.string() + ": has " + std::to_string(lines.size() - 1) +
                " merge lines, CLIP's vocabulary needs " + std::to_string(kMergeCount));
  }
  std::vector<MergePair> merges;
  merges.reserve(kMergeCount);
  for (std::size_t i = 1; i <= kMergeCount; ++i) {
    const auto fields = split_fields(lines[i]);
    if (fields.size() != 2) {
      throw Error(path.string() + ": line " + std::to_string(i + 1) + ": malformed merge " +
                  in_quotes(lines[i]) + " (expected two tokens)");
    }
    merges.emplace_back(fields[0], fields[1]);
  }
  return merges;
}

}  // namespace

Tokenizer Tokenizer::from_bpe_file(const std::filesystem::path& gz) {
  const std::string text = read_gzip_head(gz, 1 + kMergeCount);
  const auto lines = split_lines(text, 1 + kMergeCount);
  const auto merges = parse_merges(lines, gz);

  // The vocabulary in SimpleTokenizer's order: bytes, bytes + "</w>", merges, special tokens.
  std::vector<std::string> tokens;
  for (const auto& [byte, symbol] : bytes_to_unicode()) tokens.push_back(symbol);
  for (std::size_t b = 0; b < 256; ++b) tokens.push_back(tokens[b] + std::string(kEndOfWord));
  for (const auto& [first, second] : merges) tokens.push_back(std::string(first) + std::string(second));
  tokens.emplace_back(kStartOfText);
  tokens.emplace_back(kEndOfText);

  std::unordered_map<std::string_view, std::int32_t> vocab;
  vocab.reserve(tokens.size());
  for (std::size_t i = 0; i < tokens.size(); ++i) vocab[tokens[i]] = static_cast<std::int32_t>(i);
  return Tokenizer(vocab, tokens.size(), merges, gz, gz);
}

Tokenizer Tokenizer::from_hf_files(const std::filesystem::path& vocab_json,
                                   const std::filesystem::path& merges_txt) {
  const nlohmann::json json = parse_json(read_file(vocab_json, kMaxSmallFileBytes), vocab_json.string());
  if (!json.is_object()) throw Error(vocab_json.string() + ": not a JSON object of token ids");
  std::unordered_map<std::string_view, std::int32_t> vocab;  // keys point into json
  vocab.reserve(json.size());
  std::vector<bool> seen(json.size());
  for (auto it = json.begin(); it != json.end(); ++it) {
    const std::string& token = it.key();
    const nlohmann::json& id = it.value();
    if (!id.is_number_integer() || id.get<std::int64_t>() < 0 ||
        id.get<std::int64_t>() >= static_cast<std::int64_t>(json.size()) || seen[id.get<std::size_t>()]) {
      throw Error(vocab_json.string() + ": token " + in_quotes(token) + " has id " + json_summary(id) +
                  ": the ids must be 0.." + std::to_string(json.size() - 1) + ", each once");
    }
    seen[id.get<std::size_t>()] = true;
    vocab.emplace(token, id.get<std::int32_t>());
  }

  // CLIPTokenizer: merges.read().strip().split("\n")[1:48895]
  const std::string text = read_file(merges_txt, kMaxSmallFileBytes);
  const auto lines = split_lines(strip_ascii_space(text), 1 + kMergeCount);
  return Tokenizer(vocab, json.size(), parse_merges(lines, merges_txt), vocab_json, merges_txt);
}

Tokenizer::Tokenizer(const std::unordered_map<std::string_view, std::int32_t>& vocab, std::size_t vocab_size,
                     std::span<const MergePair> merges, const std::filesystem::path& vocab_file,
                     const std::filesystem::path& merges_file)
    : vocab_size_(vocab_size) {
  auto id_of = [&](std::string_view token) {
    auto it = vocab.find(token);
    if (it == vocab.end()) throw Error(vocab_file.string() + ": no token " + in_quotes(token));
    return it->second;
  };
  sot_id_ = id_of(kStartOfText);
  eot_id_ = id_of(kEndOfText);
  for (const auto& [byte, symbol] : bytes_to_unicode()) {
    byte_ids_[byte] = id_of(symbol);
    byte_end_ids_[byte] = id_of(symbol + std::string(kEndOfWord));
  }

  merges_.reserve(merges.size());
  std::string joined;
  for (std::size_t rank = 0; rank < merges.size(); ++rank) {
    // Not a structured binding: clang 14 (the fuzz build) cannot capture one in a lambda.
    const std::string_view first = merges[rank].first, second = merges[rank].second;
    auto merge_id = [&](std::string_view token) {
      auto it = vocab.find(token);
      if (it == vocab.end()) {
        throw Error(merges_file.string() + ": line " + std::to_string(rank + 2) + ": merge " +
                    in_quotes(std::string(first) + " " + std::string(second)) + " uses or makes " +
                    in_quotes(token) + ", which is not in the vocabulary");
      }
      return it->second;
    };
    joined.assign(first).append(second);
    const std::uint64_t key = pair_key(merge_id(first), merge_id(second));
    // A repeated pair keeps its last rank, as dict(zip(merges, range(...))) does.
    merges_[key] = {static_cast<std::int32_t>(rank), merge_id(joined)};
  }
}

// simple_tokenizer.py's bpe(): repeatedly join every non-overlapping occurrence (left to right)
// of the lowest-ranked adjacent pair until no adjacent pair is a merge.
void Tokenizer::append_bpe(std::string_view piece, bool end_of_word, std::vector<std::int32_t>& ids) const {
  std::vector<std::int32_t> word;
  word.reserve(piece.size());
  for (char c : piece) word.push_back(byte_ids_[static_cast<unsigned char>(c)]);
  if (end_of_word) word.back() = byte_end_ids_[static_cast<unsigned char>(piece.back())];

  while (word.size() > 1) {
    const Merge* best = nullptr;
    std::int32_t left = 0, right = 0;
    for (std::size_t i = 0; i + 1 < word.size(); ++i) {
      auto it = merges_.find(pair_key(word[i], word[i + 1]));
      if (it != merges_.end() && (!best || it->second.rank < best->rank)) {
        best = &it->second, left = word[i], right = word[i + 1];
      }
    }
    if (!best) break;
    std::size_t out = 0;
    for (std::size_t i = 0; i < word.size(); ++out) {
      if (i + 1 < word.size() && word[i] == left && word[i + 1] == right) {
        word[out] = best->id;
        i += 2;
      } else {
        word[out] = word[i++];
      }
    }
    word.resize(out);
  }
  ids.insert(ids.end(), word.begin(), word.end());
}

std::vector<std::int32_t> Tokenizer::encode(std::string_view text, std::size_t max_tokens) const {
  std::vector<std::int32_t> ids{sot_id_};
  for (const std::string& piece : detail::pretokenize(text)) {
    if (ids.size() > max_tokens) return ids;
    // The special tokens are in the vocabulary as they are; simple_tokenizer never BPEs them.
    if (piece == kStartOfText) {
      ids.push_back(sot_id_);
    } else if (piece == kEndOfText) {
      ids.push_back(eot_id_);
    } else {
      for (std::size_t start = 0; start < piece.size() && ids.size() <= max_tokens; start += kMaxBpePiece)
        append_bpe(std::string_view(piece).substr(start, kMaxBpePiece), start + kMaxBpePiece >= piece.size(), ids);
    }
  }
  ids.push_back(eot_id_);
  return ids;
}

std::vector<std::int32_t> fit_to_context(std::span<const std::int32_t> ids, int context_length,
                                         std::int32_t eot_id) {
  if (context_length <= 0) {
    throw Error("context length must be positive, not " + std::to_string(context_length));
  }
  const auto length = static_cast<std::size_t>(context_length);
  std::vector<std::int32_t> out(length, 0);
  std::copy_n(ids.begin(), std::min(ids.size(), length), out.begin());
  if (ids.size() > length) out.back() = eot_id;
  return out;
}

namespace detail {

std::string clean_text(std::string_view text) {
  // basic_clean (ftfy as the identity), then whitespace_clean, then .lower()
  const std::u32string unescaped = html_unescape(html_unescape(decode_utf8(text)));
  const std::u32string collapsed = collapse_whitespace(strip(unescaped));
  return encode_utf8(lowercase(strip(collapsed)));
}

std::vector<std::string> pretokenize(std::string_view text) {
  const std::string clean = clean_text(text);
  const pcre2_code* pattern = pretoken_pattern();
  Pcre2MatchData match(pcre2_match_data_create_from_pattern(pattern, nullptr), &pcre2_match_data_free);
  if (!match) throw std::bad_alloc();
  std::vector<std::string> pieces;
  const auto* subject = reinterpret_cast<PCRE2_SPTR>(clean.data());
  // The cleaned text is valid UTF-8 by construction, so PCRE2 need not check it again.
  for (PCRE2_SIZE offset = 0;;) {
    const int status =
        pcre2_match(pattern, subject, clean.size(), offset, PCRE2_NO_UTF_CHECK, match.get(), nullptr);
    if (status == PCRE2_ERROR_NOMATCH) break;
    if (status < 0) {
      PCRE2_UCHAR message[256];
      pcre2_get_error_message(status, message, sizeof message);
      throw Error("cannot pre-tokenize a text of " + std::to_string(text.size()) +
                  " bytes: " + reinterpret_cast<const char*>(message));
    }
    const PCRE2_SIZE* range = pcre2_get_ovector_pointer(match.get());
    pieces.emplace_back(clean.substr(range[0], range[1] - range[0]));
    offset = range[1];
  }
  return pieces;
}

}  // namespace detail
}  // namespace fmloc
