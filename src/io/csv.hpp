#pragma once
// The text files users hand fmloc (poses.csv, results, label scores): RFC-4180 CSV and the pieces
// that make every error name the file and line.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

// A field's text in a message: quoted, line breaks escaped so that the message stays one line.
std::string as_quoted(std::string_view text);

// A line of an input file, for messages: "<dir>/poses.csv:12: <problem>".
struct Location {
  const std::filesystem::path& file;
  int line;

  [[noreturn]] void fail(const std::string& problem) const;
};

// The fields of one row of an input file and the line the row starts on.
struct Record {
  int line;
  std::vector<std::string> fields;
};

std::string_view without_bom(std::string_view text);

// RFC 4180: comma-separated fields, a field quoted with " when it holds commas, quotes ("") or
// line breaks. Rows end with LF or CRLF; empty rows are skipped. A UTF-8 BOM is skipped.
std::vector<Record> parse_csv(std::string_view text, const std::filesystem::path& file);

// Whitespace-separated fields, blank lines and lines whose first field starts with # skipped: TUM's
// text files, hloc's pairs. A UTF-8 BOM is skipped.
std::vector<Record> parse_spaced_text(std::string_view text);

// A finite decimal number; otherwise fails naming the column and the text.
double parse_number(std::string_view text, std::string_view column, const Location& where);

// A CSV field: quoted when it holds a comma, a quote or a line break.
std::string csv_field(std::string_view text);

}  // namespace fmloc
