// The AVX-512 loops of bench/peak_loops.h, compiled alone for x86-64-v4 with AVX512_BF16
// (bench/CMakeLists.txt); nn_suite.cc calls them only where the CPU runs them.
#include <immintrin.h>

#include "bench/peak_loops.h"

namespace cher::bench {
namespace {

// the lanes' sum (not _mm512_reduce_add_ps: GCC 12 warns falsely, -Wuninitialized, inside it)
float LaneSum(__m512 v) {
  alignas(64) float lanes[16];
  _mm512_store_ps(lanes, v);
  float sum = 0.0f;
  for (const float lane : lanes) sum += lane;
  return sum;
}

}  // namespace

float Fp32FmaLoop512(int64_t rounds, float x) {
  // c ← c·a + b converges to b / (1 − a): no accumulator overflows or goes subnormal
  const __m512 a = _mm512_set1_ps(x);
  const __m512 b = _mm512_set1_ps(1.0f - x);
  __m512 c[kPeakChains512];
  for (int j = 0; j < kPeakChains512; ++j) c[j] = _mm512_set1_ps(static_cast<float>(j));
  for (int64_t r = 0; r < rounds; ++r) {
#pragma GCC unroll 16
    for (int j = 0; j < kPeakChains512; ++j) c[j] = _mm512_fmadd_ps(c[j], a, b);
  }
  __m512 sum = c[0];
  for (int j = 1; j < kPeakChains512; ++j) sum = _mm512_add_ps(sum, c[j]);
  return LaneSum(sum);
}

float Bf16DotLoop512(int64_t rounds, float x) {
  // c ← c + a₀b₀ + a₁b₁ per lane: grows by 2x² a round, far from overflow in any timed call
  const __m512 v = _mm512_set1_ps(x);
  const __m512bh a = _mm512_cvtne2ps_pbh(v, v);
  const __m512bh b = a;
  __m512 c[kPeakChains512];
  for (int j = 0; j < kPeakChains512; ++j) c[j] = _mm512_set1_ps(static_cast<float>(j));
  for (int64_t r = 0; r < rounds; ++r) {
#pragma GCC unroll 16
    for (int j = 0; j < kPeakChains512; ++j) c[j] = _mm512_dpbf16_ps(c[j], a, b);
  }
  __m512 sum = c[0];
  for (int j = 1; j < kPeakChains512; ++j) sum = _mm512_add_ps(sum, c[j]);
  return LaneSum(sum);
}

}  // namespace cher::bench
