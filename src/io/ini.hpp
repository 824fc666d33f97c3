#pragma once
// .ini files read as Python's configparser.ConfigParser() reads them (Python 3.11, the defaults):
// [sections] (case-sensitive), keys case-insensitive (lower-cased), `key = value` or `key: value`
// split at the first delimiter, whole-line comments starting with # or ; (no inline comments: a
// value may hold #), whitespace stripped, indented continuation lines joined with newlines, a
// [DEFAULT] section whose keys every section inherits, and %(key)s interpolation with %% for %.
// A repeated section or key in one file is an error, as in configparser's strict mode.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fmloc {

class IniFile {
 public:
  // Parses text; `source` (the file name) starts every error message, with the line number.
  IniFile(std::string_view text, std::string source);
  // The file, read with read_file's small-file cap.
  static IniFile read(const std::filesystem::path& file);

  const std::string& source() const { return source_; }
  std::vector<std::string> sections() const;  // in file order, without DEFAULT
  bool has_section(std::string_view section) const;
  // The section's keys (lower-cased) and those of [DEFAULT], sorted; empty for an absent section.
  std::vector<std::string> keys(std::string_view section) const;
  // The interpolated value of section's key (any case), falling back to [DEFAULT]; nullopt when
  // the section or the key is absent. Throws fmloc::Error for a bad interpolation.
  std::optional<std::string> get(std::string_view section, std::string_view key) const;

 private:
  struct Section {
    std::string name;
    std::map<std::string, std::string, std::less<>> values;  // lower-cased key -> raw value
  };
  const std::string* raw(const Section& section, std::string_view key) const;
  std::string interpolate(const Section& section, std::string_view key, const std::string& value, int depth,
                          int& expansions) const;

  std::string source_;
  std::vector<Section> sections_;
  Section defaults_{"DEFAULT", {}};
};

// ASCII lower case (configparser's optionxform for the keys of official configs).
std::string ascii_lower(std::string_view text);

}  // namespace fmloc
