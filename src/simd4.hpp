// Four doubles side by side, for the branch-and-bound kernels (internal to the library).
//
// GCC's vector extension: elementwise IEEE arithmetic, so a kernel written in V4 gives the same
// values as its scalar form. Written out rather than left to the auto-vectoriser, which kept the
// kernels' running minima, maxima and recurrences in scalar registers. Each kernel is compiled
// twice, for AVX2 and for the baseline x86-64 (two SSE2 halves), and picked once per process by
// has_avx2().
#pragma once

#include <cstring>

namespace rcgain::simd {

typedef double V4 __attribute__((vector_size(32)));
constexpr int kWidth = 4;

/// v ← x[0..4), any alignment (one vmovupd; into a reference: a V4 returned by value outside AVX
/// code changes the ABI).
[[gnu::always_inline]] inline void load(V4& v, const double* x) { std::memcpy(&v, x, sizeof v); }

/// The processor runs AVX2 (asked once).
inline bool has_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
}

}  // namespace rcgain::simd
