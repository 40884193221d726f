#pragma once
/// @file
/// Register-only loops of one instruction on independent accumulators, which time this core's
/// arithmetic peak (bench/nn_suite.cc's `*_peak_1core_gflop_per_s` rows). Each returns the sum of
/// its accumulators, so that no round can be left out. The AVX-512 loops are in this build where
/// CHER_BENCH_PEAK_AVX512 is 1 (bench/peak_loops_avx512.cc, compiled for x86-64-v4 with
/// AVX512_BF16 where the compiler takes it), the AVX2 loop where the build's flags have FMA; call
/// each only on a CPU that runs it.

#include <cstdint>

namespace cher::bench {

/// Instructions one round of each loop issues, each on its own accumulator.
inline constexpr int kPeakChains512 = 16;
inline constexpr int kPeakChains256 = 12;  // AVX2 has 16 registers: 12 accumulators and 2 operands

/// `rounds` × kPeakChains512 vfmadd231ps on zmm registers: 16 lanes × 2 flops = 32 flops each.
float Fp32FmaLoop512(int64_t rounds, float x);

/// `rounds` × kPeakChains512 vdpbf16ps on zmm registers: 16 lanes × 2 bf16 products, each a
/// multiply and an add, = 64 flops each.
float Bf16DotLoop512(int64_t rounds, float x);

/// `rounds` × kPeakChains256 vfmadd231ps on ymm registers: 8 lanes × 2 flops = 16 flops each.
float Fp32FmaLoop256(int64_t rounds, float x);

}  // namespace cher::bench
