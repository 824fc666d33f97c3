#pragma once
// One head of scaled dot-product attention over one sequence, as register-blocked tiles: q kᵀ in
// 6-row tiles of two vectors' columns, a vectorised softmax, and p v in 6-row tiles of up to four
// vectors' columns, all at the widest vector width the CPU has (AVX-512 or AVX2, chosen at run
// time). oneDNN's per-head sgemm calls spend most of their time on setup at these sizes (50-257
// rows, 64 columns), and the softmax between them was scalar.
#include <cstddef>

namespace fmloc {

// Whether attend_head runs for this head width on this CPU: it needs AVX2 with FMA or AVX-512F,
// and a head width that is a multiple of the vector length (8 floats; 16 for AVX-512).
bool attention_kernel_fits(int head_dim);

// Floats of scratch attend_head needs for a sequence of `length` rows.
std::size_t attention_scratch_floats(int length, int head_dim);

// out[i][0..head_dim) = softmax(scale · q_i · kⱼ) over j (j <= i when causal) · vⱼ, for i < length.
// Row r of q, k and v starts at q + r·ld, k + r·ld, v + r·ld; row i of out at out + i·ldo. Only
// when attention_kernel_fits(head_dim).
void attend_head(const float* q, const float* k, const float* v, int ld, int length, int head_dim, bool causal,
                 float scale, float* out, int ldo, float* scratch);

}  // namespace fmloc
