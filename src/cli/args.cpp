#include "cli/args.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "fmloc/error.hpp"

namespace fmloc::cli {

Args::Args(std::string command, const std::vector<std::string>& argv, const std::vector<OptionSpec>& options)
    : command_(std::move(command)) {
  auto spec_of = [&](const std::string& name) -> const OptionSpec& {
    auto it = std::find_if(options.begin(), options.end(), [&](const OptionSpec& o) { return o.name == name; });
    if (it == options.end()) throw Error("unknown option --" + name + " (see " + command_ + " --help)");
    return *it;
  };
  bool options_done = false;
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& arg = argv[i];
    if (options_done || arg.size() < 3 || arg.compare(0, 2, "--") != 0) {
      if (!options_done && arg == "--") {
        options_done = true;
        continue;
      }
      positionals_.push_back(arg);
      continue;
    }
    const std::size_t eq = arg.find('=');
    const std::string name = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    const OptionSpec& spec = spec_of(name);
    if (!spec.takes_value) {
      if (eq != std::string::npos) throw Error("--" + name + " takes no value");
      flags_.insert(name);
    } else if (eq != std::string::npos) {
      values_[name].push_back(arg.substr(eq + 1));
    } else if (i + 1 < argv.size()) {
      values_[name].push_back(argv[++i]);
    } else {
      throw Error("--" + name + " needs a value");
    }
  }
}

const std::vector<std::string>& Args::all(const std::string& name) const {
  static const std::vector<std::string> none;
  auto it = values_.find(name);
  return it == values_.end() ? none : it->second;
}

std::optional<std::string> Args::last(const std::string& name) const {
  const auto& v = all(name);
  if (v.empty()) return std::nullopt;
  return v.back();
}

std::string Args::required(const std::string& name) const {
  auto v = last(name);
  if (!v) throw Error("--" + name + " is required (see " + command_ + " --help)");
  return *v;
}

int Args::non_negative_int(const std::string& name, int fallback) const {
  auto v = last(name);
  if (!v) return fallback;
  std::size_t used = 0;
  int n = -1;
  try {
    n = std::stoi(*v, &used);
  } catch (const std::exception&) {
  }
  if (n < 0 || used != v->size()) throw Error("--" + name + " expects a non-negative integer, got '" + *v + "'");
  return n;
}

int Args::positive_int(const std::string& name, int fallback) const {
  const int n = non_negative_int(name, fallback);
  if (n == 0) throw Error("--" + name + " must be at least 1");
  return n;
}

double Args::number(const std::string& name, double fallback) const {
  auto v = last(name);
  if (!v) return fallback;
  double x = 0;
  const auto [end, ec] = std::from_chars(v->data(), v->data() + v->size(), x);
  if (ec != std::errc() || end != v->data() + v->size() || !std::isfinite(x))
    throw Error("--" + name + " expects a number, got '" + *v + "'");
  return x;
}

}  // namespace fmloc::cli
