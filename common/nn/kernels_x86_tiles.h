#pragma once
// The register tiles under the x86 kernels (kernels_x86.cc, kernels_patches_x86.cc): the vector
// types of AVX2 + FMA and AVX-512, and the tiles and row blocks every product is made of. Each
// file that includes it is compiled once per kernel set (CHER_NN_KERNEL_SET), and everything
// here has internal linkage, so the sets never share a function (kernels_x86.cc says why).
#include "common/nn/kernels.h"

#if CHER_NN_AVX2

#include <immintrin.h>

#include <cstdint>

#ifndef CHER_NN_KERNEL_SET
#define CHER_NN_KERNEL_SET base
#endif

namespace cher::nn::internal::CHER_NN_KERNEL_SET {
namespace {

inline int Min(int a, int b) { return a < b ? a : b; }

// 8 lanes of AVX2; tail lanes through a vector mask.
struct Avx2 {
  using V = __m256;
  using Mask = __m256i;
  static constexpr int kLanes = 8;
  static constexpr int kTileCols = 6;  // 12 accumulators + 2 A vectors + 1 broadcast of 16 ymm
  static constexpr const char* kName = "avx2-fma";

  static Mask FirstLanes(int n) {  // n in 1..8
    alignas(32) static const int32_t kTable[16] = {-1, -1, -1, -1, -1, -1, -1, -1,
                                                   0,  0,  0,  0,  0,  0,  0,  0};
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kTable + 8 - n));
  }
  static V Load(const float* p) { return _mm256_loadu_ps(p); }
  static V LoadMasked(const float* p, Mask m) { return _mm256_maskload_ps(p, m); }
  static void Store(float* p, V x) { _mm256_storeu_ps(p, x); }
  static void StoreMasked(float* p, Mask m, V x) { _mm256_maskstore_ps(p, m, x); }
  static V Broadcast(const float* p) { return _mm256_broadcast_ss(p); }
  static V Fma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static V Zero() { return _mm256_setzero_ps(); }
  static V Relu(V x) { return _mm256_max_ps(x, _mm256_setzero_ps()); }
  static V Add(V a, V b) { return _mm256_add_ps(a, b); }
  // x where gate > 0, else 0
  static V KeepWherePositive(V x, V gate) {
    return _mm256_and_ps(x, _mm256_cmp_ps(gate, _mm256_setzero_ps(), _CMP_GT_OQ));
  }
};

#ifdef __AVX512F__
// 16 lanes of AVX-512; tail lanes through a 16-bit mask.
struct Avx512 {
  using V = __m512;
  using Mask = __mmask16;
  static constexpr int kLanes = 16;
  static constexpr int kTileCols = 12;  // 24 accumulators + 2 A vectors + 1 broadcast of 32 zmm
  static constexpr const char* kName = "avx512";

  static Mask FirstLanes(int n) { return static_cast<Mask>((1u << n) - 1u); }
  static V Load(const float* p) { return _mm512_loadu_ps(p); }
  static V LoadMasked(const float* p, Mask m) { return _mm512_maskz_loadu_ps(m, p); }
  static void Store(float* p, V x) { _mm512_storeu_ps(p, x); }
  static void StoreMasked(float* p, Mask m, V x) { _mm512_mask_storeu_ps(p, m, x); }
  static V Broadcast(const float* p) { return _mm512_set1_ps(*p); }
  static V Fma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static V Zero() { return _mm512_setzero_ps(); }
  // as a masked move: GCC 12 warns falsely inside _mm512_max_ps
  static V Relu(V x) { return KeepWherePositive(x, x); }
  static V Add(V a, V b) { return _mm512_add_ps(a, b); }
  static V KeepWherePositive(V x, V gate) {
    return _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(gate, _mm512_setzero_ps(), _CMP_GT_OQ), x);
  }
};
using Isa = Avx512;
#else
using Isa = Avx2;
#endif

using V = Isa::V;
using Mask = Isa::Mask;
constexpr int kLanes = Isa::kLanes;
constexpr int kPanelRows = 2 * kLanes;  // rows of a tile: two vectors
constexpr int kTileCols = Isa::kTileCols;

// Loads vector `v` of a tile column; the last one through `mask` when the tile is ragged.
template <bool kMasked>
inline V LoadLane(const float* p, int v, int last, Mask mask) {
  if (kMasked && v == last) return Isa::LoadMasked(p + v * kLanes, mask);
  return Isa::Load(p + v * kLanes);
}

template <bool kMasked>
inline void StoreLane(float* p, int v, int last, Mask mask, V x) {
  if (kMasked && v == last) {
    Isa::StoreMasked(p + v * kLanes, mask, x);
  } else {
    Isa::Store(p + v * kLanes, x);
  }
}

// How a tile starts and ends.
enum class Mode { kProduct, kBias, kBiasRelu, kReluMask, kAccumulate };

// One tile of C: kVecs vectors of rows (the last one masked when kMasked) by kCols columns, over
// the whole depth k. A is read down its columns (stride lda per step of k). B's element (p, j)
// is b[p + j·ldb] (NN) or b[j + p·ldb] (kTransB, the NT product).
template <int kVecs, int kCols, bool kMasked, bool kTransB, Mode kMode>
inline void Tile(int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
                 const float* aux, int ldaux, Mask mask) {
  constexpr int kLast = kVecs - 1;
  V acc[kVecs][kCols];
  // start from zero, the bias, or C itself
#pragma GCC unroll 16
  for (int v = 0; v < kVecs; ++v) {
    V init = Isa::Zero();
    if constexpr (kMode == Mode::kBias || kMode == Mode::kBiasRelu) {
      init = LoadLane<kMasked>(aux, v, kLast, mask);
    }
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      if constexpr (kMode == Mode::kAccumulate) {
        acc[v][j] = LoadLane<kMasked>(c + static_cast<int64_t>(j) * ldc, v, kLast, mask);
      } else {
        acc[v][j] = init;
      }
    }
  }
  // rank-1 updates down the depth
  for (int p = 0; p < k; ++p) {
    V av[kVecs];
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v) av[v] = LoadLane<kMasked>(a, v, kLast, mask);
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      const V bj = Isa::Broadcast(kTransB ? b + j : b + static_cast<int64_t>(j) * ldb);
#pragma GCC unroll 16
      for (int v = 0; v < kVecs; ++v) acc[v][j] = Isa::Fma(av[v], bj, acc[v][j]);
    }
    a += lda;
    b += kTransB ? ldb : 1;
  }
  // finish and store
#pragma GCC unroll 16
  for (int j = 0; j < kCols; ++j) {
    float* cj = c + static_cast<int64_t>(j) * ldc;
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v) {
      V x = acc[v][j];
      if constexpr (kMode == Mode::kBiasRelu) x = Isa::Relu(x);
      if constexpr (kMode == Mode::kReluMask) {
        x = Isa::KeepWherePositive(
            x, LoadLane<kMasked>(aux + static_cast<int64_t>(j) * ldaux, v, kLast, mask));
      }
      StoreLane<kMasked>(cj, v, kLast, mask, x);
    }
  }
}

// The remainder tile of `rest` (1 .. kTileCols − 1) columns, dispatched to its instantiation.
template <int kVecs, bool kMasked, bool kTransB, Mode kMode, int kCols = 1>
inline void RestTile(int rest, int k, const float* a, int lda, const float* b, int ldb, float* c,
                     int ldc, const float* aux, int ldaux, Mask mask) {
  if constexpr (kCols < kTileCols) {
    if (rest == kCols) {
      Tile<kVecs, kCols, kMasked, kTransB, kMode>(k, a, lda, b, ldb, c, ldc, aux, ldaux, mask);
    } else {
      RestTile<kVecs, kMasked, kTransB, kMode, kCols + 1>(rest, k, a, lda, b, ldb, c, ldc, aux,
                                                          ldaux, mask);
    }
  }
}

// A row block of C (up to kPanelRows rows) across all n columns, in tiles of kTileCols.
template <int kVecs, bool kMasked, bool kTransB, Mode kMode>
void RowBlock(int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
              const float* aux, int ldaux, Mask mask) {
  // B's column j starts at b + j·ldb (NN) or b + j (NT); the mask's at aux + j·ldaux
  const int64_t b_col = kTransB ? 1 : ldb;
  const int64_t aux_col = kMode == Mode::kReluMask ? ldaux : 0;
  // as few tiles as full width allows, their widths differing by at most one: a narrow tail
  // tile (128 = 21·6 + 2) has too few accumulators to hide the FMA latency
  const int tiles = (n + kTileCols - 1) / kTileCols;
  const int narrow = n / tiles, wide_tiles = n % tiles;
  int j = 0;
  for (int t = 0; t < tiles; ++t) {
    const int cols = narrow + (t < wide_tiles ? 1 : 0);
    const float* bj = b + j * b_col;
    float* cj = c + j * static_cast<int64_t>(ldc);
    const float* auxj = aux + j * aux_col;
    if (cols == kTileCols) {
      Tile<kVecs, kTileCols, kMasked, kTransB, kMode>(k, a, lda, bj, ldb, cj, ldc, auxj, ldaux,
                                                      mask);
    } else {
      RestTile<kVecs, kMasked, kTransB, kMode>(cols, k, a, lda, bj, ldb, cj, ldc, auxj, ldaux,
                                               mask);
    }
    j += cols;
  }
}

// Depth per pass of GemmNTAccumulate. A convolution's weight gradient sums over every output
// position of the batch (k = 32 768 for the visual critic's first layer): over the whole depth at
// once, each column tile streams A and its strip of B from memory again. In passes of this depth
// they stay in L2 for all the tiles. Each element still adds its terms in the order of p (a pass
// ends by storing the accumulators and the next loads them), so the result is the same bits.
constexpr int kAccumulateDepth = 256;

}  // namespace
}  // namespace cher::nn::internal::CHER_NN_KERNEL_SET

#endif  // CHER_NN_AVX2
