// The AVX2 loop of bench/peak_loops.h, compiled with the build's flags (x86-64-v3 by default):
// the fp32 peak where the nn kernels in use are the AVX2 + FMA set.
#include "bench/peak_loops.h"

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>

namespace cher::bench {

float Fp32FmaLoop256(int64_t rounds, float x) {
  // c ← c·a + b converges to b / (1 − a): no accumulator overflows or goes subnormal
  const __m256 a = _mm256_set1_ps(x);
  const __m256 b = _mm256_set1_ps(1.0f - x);
  __m256 c[kPeakChains256];
  for (int j = 0; j < kPeakChains256; ++j) c[j] = _mm256_set1_ps(static_cast<float>(j));
  for (int64_t r = 0; r < rounds; ++r) {
#pragma GCC unroll 12
    for (int j = 0; j < kPeakChains256; ++j) c[j] = _mm256_fmadd_ps(c[j], a, b);
  }
  __m256 sum = c[0];
  for (int j = 1; j < kPeakChains256; ++j) sum = _mm256_add_ps(sum, c[j]);
  const __m128 half = _mm_add_ps(_mm256_castps256_ps128(sum), _mm256_extractf128_ps(sum, 1));
  const __m128 pairs = _mm_add_ps(half, _mm_movehl_ps(half, half));
  return _mm_cvtss_f32(_mm_add_ss(pairs, _mm_movehdup_ps(pairs)));
}

}  // namespace cher::bench
#endif
