#pragma once
// Python keywords from the options tables (fmloc/options.hpp): a bound callable takes the rows'
// keywords as **kwargs, converted by the row's type, and its docstring lists them with their
// defaults and help. fmloc/__init__.py gives it an inspect.Signature from the same rows (_options
// and _keywords), and python/stubgen.py writes them into __init__.pyi.
#include <fmt/format.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "fmloc/options.hpp"

namespace fmloc::python {

namespace py = pybind11;

// A Python value as a row of this type takes it; throws fmloc::Error saying what it expects.
OptionValue option_value(const py::handle& value, OptionType type);
// An option's value as Python has it: None (unset), bool, int, float, str or a list of str.
py::object python_value(const OptionValue& value);
// "keyword must be 'a', 'b' or 'c', not 'd' (the enum's own error)".
Error not_a_choice(const std::string& keyword, const std::vector<std::string>& choices, const py::handle& value,
                   const Error& error);
// "  keyword (default): help" lines of a table's rows.
std::string keyword_line(const std::string& keyword, const std::string& shown_default, const std::string& help);
// _keywords[callable] = (table name, skipped keywords), for fmloc/__init__.py's signatures.
void record_keywords(py::module_& m, const std::string& callable, const std::string& table,
                     const std::vector<std::string>& skip);

// The keywords of one options struct that one bound callable takes: every row with a keyword but
// those of `skip` (taken explicitly, or not meant for this callable).
template <class Options>
class Keywords {
 public:
  explicit Keywords(std::string callable, std::vector<std::string> skip = {})
      : callable_(std::move(callable)), skip_(std::move(skip)) {}

  // Sets the fields the keywords name. A keyword that is no option of the callable raises
  // TypeError; a value of the wrong type or name fmloc.Error naming the keyword. None is the
  // default (unset, for an optional row).
  void fill(Options& options, const py::kwargs& kwargs) const {
    for (const auto& [key, value] : kwargs) {
      const std::string keyword = py::str(key);
      const OptionRow<Options>* row = find(keyword);
      if (!row)
        throw py::type_error(fmt::format("{}() got an unexpected keyword argument '{}'", callable_, keyword));
      set(options, *row, value);
    }
  }
  Options from(const py::kwargs& kwargs) const {
    Options options;
    fill(options, kwargs);
    return options;
  }
  // One keyword given explicitly (a required one, as build_map's model).
  void set(Options& options, const std::string& keyword, const py::handle& value) const {
    const OptionRow<Options>* row = find(keyword, true);
    if (!row) throw std::logic_error(fmt::format("{} has no keyword {}", option_table<Options>().name, keyword));
    set(options, *row, value);
  }

  // `text`, then the keywords with their defaults and help.
  std::string doc(const std::string& text) const {
    std::string out = text + "\n\nOptions (" + option_table<Options>().name + "):";
    for (const OptionRow<Options>& row : option_table<Options>().rows)
      if (taken(row)) {
        const std::string shown = row.default_help.empty() ? show_option(row.get(Options{})) : row.default_help;
        out += "\n" + keyword_line(row.keyword, shown, row.help);
      }
    return out;
  }

  void record(py::module_& m) const { record_keywords(m, callable_, option_table<Options>().name, skip_); }

 private:
  bool taken(const OptionRow<Options>& row) const {
    return !row.keyword.empty() && std::find(skip_.begin(), skip_.end(), row.keyword) == skip_.end();
  }
  const OptionRow<Options>* find(const std::string& keyword, bool skipped_too = false) const {
    for (const OptionRow<Options>& row : option_table<Options>().rows)
      if (row.keyword == keyword && (skipped_too || taken(row))) return &row;
    return nullptr;
  }
  static void set(Options& options, const OptionRow<Options>& row, const py::handle& value) {
    try {
      const bool unset = !row.unset_word.empty() && py::isinstance<py::str>(value) && value.cast<std::string>() == row.unset_word;
      row.set(options, value.is_none() ? row.get(Options{}) : unset ? OptionValue{} : option_value(value, row.type));
    } catch (const Error& e) {
      if (row.type == OptionType::Choice && py::isinstance<py::str>(value)) throw not_a_choice(row.keyword, row.choices, value, e);
      throw Error(fmt::format("{}: {}", row.keyword, e.what()));
    }
  }

  std::string callable_;
  std::vector<std::string> skip_;
};

}  // namespace fmloc::python
