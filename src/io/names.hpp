#pragma once
// The one convention of every enum's names: X_name(value) gives its name, parse_X(name) gives the
// value back through parse_name, and any other name is one error listing the names.
#include <initializer_list>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "fmloc/core.hpp"

namespace fmloc {

// The value of `all` whose name_of is `name`; else fmloc::Error "'name' is not a WHAT (a, b or c)".
template <class Enum, class NameOf>
Enum parse_name(std::string_view name, std::initializer_list<Enum> all, NameOf name_of, std::string_view what) {
  std::string names;
  std::size_t i = 0;
  for (const Enum value : all) {
    if (name_of(value) == name) return value;
    names += i == 0 ? "" : i + 1 == all.size() ? " or " : ", ";
    names += name_of(value);
    ++i;
  }
  throw Error(fmt::format("'{}' is not a {} ({})", name, what, names));
}

}  // namespace fmloc
