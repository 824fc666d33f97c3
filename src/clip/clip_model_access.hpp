#pragma once
// Loading a ClipModel with a kernel precision the public options do not offer: the bf16
// emulation (KernelPrecision::Bf16Emulated) that lets the accuracy test run on every CPU.
#include <filesystem>

#include "clip/linear.hpp"
#include "fmloc/clip.hpp"

namespace fmloc {

struct ClipModelAccess {
  // ClipModel::load with the dense layers at `precision` (options.precision is not consulted).
  static ClipModel load(const std::filesystem::path& directory, const ClipOptions& options, KernelPrecision precision);
};

}  // namespace fmloc
