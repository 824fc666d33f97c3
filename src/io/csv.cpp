#include "io/csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>

#include "fmloc/core.hpp"
#include "io/text.hpp"

namespace fmloc {

namespace fs = std::filesystem;

std::string as_quoted(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '\n')
      out += "\\n";
    else if (c == '\r')
      out += "\\r";
    else
      out += c;
  }
  return out + '"';
}

void Location::fail(const std::string& problem) const {
  throw Error(fmt::format("{}:{}: {}", file.string(), line, problem));
}

std::string_view without_bom(std::string_view text) {
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  return text;
}

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return lines;
}

std::vector<Record> parse_words(std::string_view text) {
  constexpr std::string_view kSpace = " \t\r\v\f";
  std::vector<Record> records;
  int line = 0;
  for (const std::string_view row : split_lines(without_bom(text))) {
    Record record{++line, {}};
    for (std::size_t p = row.find_first_not_of(kSpace); p != std::string_view::npos;) {
      const std::size_t q = row.find_first_of(kSpace, p);
      record.fields.emplace_back(row.substr(p, q - p));
      p = row.find_first_not_of(kSpace, q);
    }
    if (!record.fields.empty() && !record.fields.front().starts_with('#')) records.push_back(std::move(record));
  }
  return records;
}

std::vector<Record> parse_csv(std::string_view text, const fs::path& file) {
  text = without_bom(text);
  std::vector<Record> records;
  std::size_t i = 0;
  int line = 1;
  const auto at_row_end = [&] {
    return i == text.size() || text[i] == '\n' || (text[i] == '\r' && (i + 1 == text.size() || text[i + 1] == '\n'));
  };
  const auto skip_row_end = [&] {
    if (i < text.size() && text[i] == '\r') ++i;
    if (i < text.size()) {
      ++i;
      ++line;
    }
  };
  while (i < text.size()) {
    if (at_row_end()) {
      skip_row_end();
      continue;
    }
    Record record{line, {}};
    while (true) {
      std::string field;
      if (i < text.size() && text[i] == '"') {
        const int opened_on = line;
        for (++i;; ++i) {
          if (i == text.size()) Location{file, opened_on}.fail("quoted field is never closed");
          if (text[i] == '"') {
            if (i + 1 == text.size() || text[i + 1] != '"') break;
            ++i;  // "" stands for one quote
          } else if (text[i] == '\n') {
            ++line;
          }
          field += text[i];
        }
        ++i;  // the closing quote
        if (!at_row_end() && text[i] != ',') Location{file, line}.fail("text after the closing quote of a field");
      } else {
        const std::size_t start = i;
        for (; !at_row_end() && text[i] != ','; ++i)
          if (text[i] == '"') Location{file, line}.fail("quote inside an unquoted field (quote the whole field)");
        field = text.substr(start, i - start);
      }
      record.fields.push_back(std::move(field));
      if (at_row_end()) break;
      ++i;  // the comma
    }
    skip_row_end();
    records.push_back(std::move(record));
  }
  return records;
}

double parse_number(std::string_view text, std::string_view column, const Location& where) {
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range) where.fail(fmt::format("{} {} is out of range", column, as_quoted(text)));
  if (ec != std::errc() || end != text.data() + text.size() || text.empty())
    where.fail(fmt::format("{} {} is not a number", column, as_quoted(text)));
  if (!std::isfinite(value)) where.fail(fmt::format("{} {} is not finite", column, as_quoted(text)));
  return value;
}

std::string csv_field(std::string_view raw) {
  // Names and labels may come from other people's files and servers: the CSV is valid UTF-8.
  const std::string text = valid_utf8(raw);
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

}  // namespace fmloc
