#pragma once
// RESULTS.csv (fmloc/results.hpp) and the objects field of its rows.
#include <span>
#include <string>

#include "descriptor/descriptor.hpp"
#include "fmloc/results.hpp"

namespace fmloc {

// "label:score;..." with scores in their shortest round-trip form.
std::string objects_field(std::span<const ObjectScore> objects, std::span<const std::string> labels);

}  // namespace fmloc
