#include "io/cpu_features.hpp"

namespace fmloc {

VectorIsa vector_isa() {
#if defined(__x86_64__)
  static const VectorIsa isa = __builtin_cpu_supports("avx512f") ? VectorIsa::Avx512
                               : __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")
                                   ? VectorIsa::Avx2
                                   : VectorIsa::Baseline;
  return isa;
#else
  return VectorIsa::Baseline;
#endif
}

}  // namespace fmloc
