#pragma once
// Element-wise math for attention's softmax, for a float or a GCC vector of floats, written with
// comparisons rather than std::fmin, std::fmax and std::floor: those are library calls on
// x86-64's baseline, which keep a loop over them scalar.
#include <bit>
#include <cstdint>

namespace fmloc::vmath {

#if defined(__GNUC__)  // and clang
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // vectors wider than the baseline's: only inlined into target code
#endif

typedef float Floats8 __attribute__((vector_size(32)));
typedef float Floats16 __attribute__((vector_size(64)));
typedef std::int32_t Ints8 __attribute__((vector_size(32)));
typedef std::int32_t Ints16 __attribute__((vector_size(64)));

// Toward zero, as static_cast<std::int32_t> does, lane by lane.
[[gnu::always_inline]] inline std::int32_t truncate(float x) { return static_cast<std::int32_t>(x); }
[[gnu::always_inline]] inline Ints8 truncate(Floats8 x) { return __builtin_convertvector(x, Ints8); }
[[gnu::always_inline]] inline Ints16 truncate(Floats16 x) { return __builtin_convertvector(x, Ints16); }
[[gnu::always_inline]] inline float to_float(std::int32_t x) { return static_cast<float>(x); }
[[gnu::always_inline]] inline Floats8 to_float(Ints8 x) { return __builtin_convertvector(x, Floats8); }
[[gnu::always_inline]] inline Floats16 to_float(Ints16 x) { return __builtin_convertvector(x, Floats16); }

// e^x with a relative error below 2e-7 (Cephes' expf polynomial after reduction by ln 2).
template <typename F>
[[gnu::always_inline]] inline F exp(F x) {
  x = x > -87.0f ? x : -87.0f;  // NaN becomes -87, as std::fmax(NaN, -87) gives
  x = x < 88.0f ? x : 88.0f;
  const F t = x * 1.44269504088896341f + 0.5f;
  F n = to_float(truncate(t));
  n = n > t ? n - 1.0f : n;  // floor(t)
  const F r = x - n * 0.693359375f + n * 2.12194440e-4f;
  F p = r * 1.9875691500e-4f + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  return p * std::bit_cast<F>((truncate(n) + 127) << 23);
}

#if defined(__GNUC__)  // and clang
#pragma GCC diagnostic pop
#endif

}  // namespace fmloc::vmath
