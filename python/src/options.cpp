// options.hpp: Python values as the options tables' values, and the tables as Python sees them.
#include "options.hpp"

#include <pybind11/stl.h>

#include <functional>
#include <map>

#include "common.hpp"
#include "fmloc/align.hpp"
#include "fmloc/evaluation.hpp"
#include "fmloc/hub.hpp"
#include "fmloc/landmarks.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "fmloc/report.hpp"

namespace fmloc::python {
namespace {

std::string type_name(const py::handle& value) { return py::str(py::type::of(value).attr("__name__")); }

bool is_text(const py::handle& value) { return py::isinstance<py::str>(value) || py::hasattr(value, "__fspath__"); }

[[noreturn]] void expects(const char* what, const py::handle& value) {
  throw Error(fmt::format("expects {}, not {}", what, type_name(value)));
}

const char* type_word(OptionType type) {
  switch (type) {
    case OptionType::Flag: return "bool";
    case OptionType::Integer: return "int";
    case OptionType::Number: return "float";
    case OptionType::Text: return "str";
    case OptionType::Choice: return "choice";
    case OptionType::Texts: return "list";
  }
  return "?";
}

// The rows of a table: (keyword, default, help, type, choices, optional, default_help, value,
// unset_word), the rows without a keyword left out.
template <class Options>
py::list rows_of() {
  py::list rows;
  for (const OptionRow<Options>& row : option_table<Options>().rows)
    if (!row.keyword.empty())
      rows.append(py::make_tuple(row.keyword, python_value(row.get(Options{})), row.help, type_word(row.type),
                                 row.choices, row.optional, row.default_help, row.value, row.unset_word));
  return rows;
}

template <class Options>
std::pair<std::string, std::function<py::list()>> table_entry() {
  return {option_table<Options>().name, &rows_of<Options>};
}

}  // namespace

OptionValue option_value(const py::handle& value, OptionType type) {
  switch (type) {
    case OptionType::Flag:
      if (!py::isinstance<py::bool_>(value) && type_name(value) != "bool_") expects("True or False", value);
      return value.cast<bool>();
    case OptionType::Integer:
      if (py::isinstance<py::bool_>(value) || !py::hasattr(value, "__index__")) expects("an integer", value);
      try {
        return value.cast<std::int64_t>();
      } catch (const py::cast_error&) {
        throw Error(fmt::format("is out of range ({})", py::str(value).cast<std::string>()));
      }
    case OptionType::Number:
      if (py::isinstance<py::bool_>(value) || !py::hasattr(value, "__float__")) expects("a number", value);
      return value.cast<double>();
    case OptionType::Text:
      if (!is_text(value)) expects("a str or os.PathLike", value);
      return as_path(value).string();
    case OptionType::Choice:
      if (!py::isinstance<py::str>(value)) expects("a str", value);
      return value.cast<std::string>();
    case OptionType::Texts: {
      if (py::isinstance<py::str>(value) || py::isinstance<py::bytes>(value) || !py::isinstance<py::sequence>(value))
        expects("a list", value);
      std::vector<std::string> texts;
      for (const py::handle item : value) {
        if (py::isinstance<py::str>(item)) texts.push_back(item.cast<std::string>());
        else if (py::hasattr(item, "__index__") && !py::isinstance<py::bool_>(item))
          texts.push_back(std::to_string(item.cast<std::int64_t>()));
        else expects("a list of str", item);
      }
      return texts;
    }
  }
  return std::monostate{};
}

py::object python_value(const OptionValue& value) {
  return std::visit([](const auto& v) -> py::object {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::monostate>) return py::none();
    else return py::cast(v);
  }, value);
}

Error not_a_choice(const std::string& keyword, const std::vector<std::string>& choices, const py::handle& value,
                   const Error& error) {
  std::string names;
  for (std::size_t i = 0; i < choices.size(); ++i)
    names += fmt::format("{}'{}'", i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ", choices[i]);
  return Error(fmt::format("{} must be {}, not '{}' ({})", keyword, names, value.cast<std::string>(), error.what()));
}

std::string keyword_line(const std::string& keyword, const std::string& shown_default, const std::string& help) {
  std::string text = help;
  for (std::size_t at = text.find('\n'); at != std::string::npos; at = text.find('\n', at)) text.replace(at, 1, " ");
  return fmt::format("  {} ({}): {}", keyword, shown_default.empty() ? "none" : shown_default, text);
}

void record_keywords(py::module_& m, const std::string& callable, const std::string& table,
                     const std::vector<std::string>& skip) {
  if (!py::hasattr(m, "_keywords")) m.attr("_keywords") = py::dict();
  m.attr("_keywords")[py::str(callable)] = py::make_tuple(table, skip);
}

void register_options(py::module_& m) {
  static const std::map<std::string, std::function<py::list()>> tables{
      table_entry<AddLabelsOptions>(), table_entry<AlignOptions>(),        table_entry<ClipOptions>(),
      table_entry<CompareOptions>(),   table_entry<EmbeddingServerOptions>(), table_entry<EvalOptions>(),
      table_entry<GlobalIndexOptions>(), table_entry<LabelSuggestOptions>(), table_entry<LandmarkOptions>(),  table_entry<LlmOptions>(),
      table_entry<LocalizerOptions>(), table_entry<MapBuildOptions>(),     table_entry<MapMergeOptions>(), table_entry<PatchNetVladExtractOptions>(), table_entry<PatchNetVladMatchOptions>(),
      table_entry<PullOptions>(),
      table_entry<ReportOptions>(),    table_entry<SearchOptions>(),       table_entry<SequenceOptions>(),     table_entry<TrajectoryOptions>(),
  };
  m.def("_options",
        [](const std::string& name) {
          const auto found = tables.find(name);
          if (found == tables.end()) throw Error(fmt::format("no options table {}", name));
          return found->second();
        },
        py::arg("name"),
        "The Python keywords of an options table ('LocalizerOptions'): (keyword, default, help, type, choices, "
        "optional, default_help, value name, unset word) per row, in the table's order.");
}

}  // namespace fmloc::python
