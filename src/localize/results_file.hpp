#pragma once
// RESULTS.csv (fmloc/results.hpp) and the objects field of its rows.
#include <span>
#include <string>

#include "descriptor/descriptor.hpp"
#include "fmloc/results.hpp"

namespace fmloc {

// Whether a CSV's first row is RESULTS.csv's header (fmloc localize's own rows, not predictions).
bool is_results_header(std::span<const std::string> fields);

// "label:score;..." with scores in their shortest round-trip form.
std::string objects_field(std::span<const ObjectScore> objects, std::span<const std::string> labels);

}  // namespace fmloc
