#pragma once
// Command-line arguments of one fmloc command. Hand-written because every string must be a valid
// value: `--text=` is the empty text, `--text -_-` and `--text=--` take the value literally, and
// after `--` every argument is positional (CLI11 treats `--text=` as "no value" and takes the next
// argument instead).
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace fmloc::cli {

struct OptionSpec {
  std::string name;  // without the dashes: "text"
  bool takes_value;  // false: a flag such as --json
};

class Args {
 public:
  // Throws fmloc::Error for an unknown option, a missing value or a value given to a flag.
  Args(std::string command, const std::vector<std::string>& argv, const std::vector<OptionSpec>& options);

  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  const std::vector<std::string>& all(const std::string& name) const;  // every value, in order
  std::optional<std::string> last(const std::string& name) const;       // the last value, if any
  std::string required(const std::string& name) const;
  int positive_int(const std::string& name, int fallback) const;
  int non_negative_int(const std::string& name, int fallback) const;
  double number(const std::string& name, double fallback) const;  // a finite decimal number
  const std::vector<std::string>& positionals() const { return positionals_; }

 private:
  // Values from a TOML file (--config) for the options the command line did not give.
  void merge_config(const std::string& file, const std::vector<OptionSpec>& options);

  std::string command_;
  std::map<std::string, std::vector<std::string>> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positionals_;
};

}  // namespace fmloc::cli
