#include "cli/args.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <fmt/format.h>

#include <toml++/toml.h>

#include "fmloc/core.hpp"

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
  if (const auto config = last("config")) merge_config(*config, options);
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

void Args::merge_config(const std::string& file, const std::vector<OptionSpec>& options) {
  toml::table table;
  try {
    // Read once, a regular file only, capped: a folder, FIFO or /dev/zero is one clear error.
    table = toml::parse(read_file(file, kMaxSmallFileBytes), file);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}: {}", file, e.source().begin.line, e.description()));
  }
  for (const auto& [key, node] : table) {
    const std::string name(key.str());
    const auto spec = std::ranges::find(options, name, &OptionSpec::name);
    if (spec == options.end() || name == "config" || name == "help")
      throw Error(fmt::format("{}: unknown key '{}' for {} (keys are the long options)", file, name, command_));
    if (values_.contains(name) || flags_.contains(name)) continue;  // the command line wins
    if (!spec->takes_value) {
      if (!node.is_boolean()) throw Error(fmt::format("{}: '{}' must be true or false", file, name));
      if (node.as_boolean()->get()) flags_.insert(name);
    } else if (node.is_string()) {
      values_[name].push_back(node.as_string()->get());
    } else if (node.is_integer()) {
      values_[name].push_back(std::to_string(node.as_integer()->get()));
    } else if (node.is_floating_point()) {
      values_[name].push_back(fmt::format("{}", node.as_floating_point()->get()));
    } else {
      throw Error(fmt::format("{}: '{}' must be a string or a number", file, name));
    }
  }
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
