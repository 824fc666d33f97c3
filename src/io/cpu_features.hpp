#pragma once
// The widest vector instructions this CPU offers fmloc's own loops, detected once: AVX-512F, AVX2
// with FMA, or x86-64's baseline (SSE2), which every other architecture reports too. Loops compiled
// for each (with the target attribute) are chosen by this at run time rather than through ifunc
// (target_clones), which ThreadSanitizer cannot start.
namespace fmloc {

enum class VectorIsa { Baseline, Avx2, Avx512 };

VectorIsa vector_isa();

}  // namespace fmloc
