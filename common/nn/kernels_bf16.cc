// bfloat16 products with fp32 sums: a dense layer's three products (forward W·X, input gradient
// Wᵀ·δ, weight gradient δ·aᵀ) with both operands rounded to bfloat16 (to nearest even, by
// VCVTNE2PS2BF16) and multiplied by VDPBF16PS, which adds the products of two bf16 pairs to each
// float lane. The tiles are those of the AVX-512 float kernels (32 rows × 12 columns of C in 24
// accumulators), but each step of the depth takes two: A's row panels hold, for every pair of
// depths (2q, 2q + 1), each row's two values side by side, and B's pair (2q, 2q + 1) of a column
// is one 32-bit word, broadcast. An odd depth ends with the pair (x, 0), which adds 0. Every
// element of C is its own chain of additions down the depth, pair by pair in order, whatever
// the blocking, so the bits never depend on how rows or columns are split.
//
// Compiled apart with AVX-512 and AVX512_BF16 (common/nn/CMakeLists.txt) and called only where
// kernels.cc finds the CPU has them. As kernels_x86.cc, this file calls nothing with external
// linkage from a header (no standard-library templates): the linker keeps one copy of such a
// function for the whole binary, and it might be this file's, which other CPUs cannot run.
#include <immintrin.h>

#include <cstdint>

#include "common/nn/kernels.h"

namespace cher::nn::internal::bf16 {
namespace {

inline int Min(int a, int b) { return a < b ? a : b; }

constexpr int kLanes = 16;                   // float lanes of an accumulator
constexpr int kPanelRows = 2 * kLanes;       // rows of a tile and of a panel: two vectors
constexpr int kTileCols = 12;                // 24 accumulators + 2 A vectors + 1 broadcast
constexpr int kPairStride = 2 * kPanelRows;  // bf16 values of one depth pair of a panel
// 32-bit words of the stack buffer B is rounded into (64 KiB): 128 columns of depth 256
constexpr int kColumnWords = 16384;
// Depth of one pass of the weight gradient (even, so passes keep the call's pairs): its B,
// a few hundred columns of it, fits kColumnWords
constexpr int kPassDepth = 128;

using Mask = __mmask16;

// The first n lanes (none for n ≤ 0, all for n ≥ 16).
inline Mask FirstLanes(int n) {
  return n <= 0 ? Mask{0} : static_cast<Mask>((1u << Min(n, kLanes)) - 1u);
}

inline int Pairs(int k) { return (k + 1) / 2; }

// x0's and x1's 16 floats rounded to bf16, interleaved: x0[0], x1[0], x0[1], x1[1], …
inline __m512i RoundInterleaved(__m512 x0, __m512 x1) {
  alignas(64) static const uint16_t kOrder[32] = {0,  16, 1,  17, 2,  18, 3,  19, 4,  20, 5,
                                                  21, 6,  22, 7,  23, 8,  24, 9,  25, 10, 26,
                                                  11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  const __m512i both = reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(x1, x0));  // x0's, x1's
  return _mm512_permutexvar_epi16(_mm512_load_si512(kOrder), both);
}

// 32 consecutive floats (those past `count` read as zero) rounded to bf16, in order: as 32-bit
// words, the 16 pairs (2t, 2t + 1).
inline __m512i RoundPairs(const float* p, int count) {
  const __m512 lo = _mm512_maskz_loadu_ps(FirstLanes(count), p);
  const __m512 hi = _mm512_maskz_loadu_ps(FirstLanes(count - kLanes), p + kLanes);
  return reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(hi, lo));
}

// r[i].word[j] ↔ r[j].word[i] for a 16 × 16 matrix of 32-bit words.
inline void Transpose16x16(__m512i* r) {
  __m512i t[16];
#pragma GCC unroll 8
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_epi32(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_epi32(r[2 * i], r[2 * i + 1]);
  }
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    r[4 * i + 0] = _mm512_unpacklo_epi64(t[4 * i + 0], t[4 * i + 2]);
    r[4 * i + 1] = _mm512_unpackhi_epi64(t[4 * i + 0], t[4 * i + 2]);
    r[4 * i + 2] = _mm512_unpacklo_epi64(t[4 * i + 1], t[4 * i + 3]);
    r[4 * i + 3] = _mm512_unpackhi_epi64(t[4 * i + 1], t[4 * i + 3]);
  }
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    t[i] = _mm512_shuffle_i32x4(r[i], r[i + 4], 0x88);
    t[i + 4] = _mm512_shuffle_i32x4(r[i], r[i + 4], 0xdd);
    t[i + 8] = _mm512_shuffle_i32x4(r[i + 8], r[i + 12], 0x88);
    t[i + 12] = _mm512_shuffle_i32x4(r[i + 8], r[i + 12], 0xdd);
  }
#pragma GCC unroll 8
  for (int i = 0; i < 8; ++i) {
    r[i] = _mm512_shuffle_i32x4(t[i], t[i + 8], 0x88);
    r[i + 8] = _mm512_shuffle_i32x4(t[i], t[i + 8], 0xdd);
  }
}

// Rounds rows [0, rows) of A (k columns, lda) into bf16 pairs along the depth: pair q of the 16
// rows from 16·g on goes to out + q·stride + 32·g (in bf16 values), two values a row. Rows past
// `rows` of the last group, and the depth past k, are zero.
void PackPairs(int rows, int k, const float* a, int64_t lda, uint16_t* out, int64_t stride) {
  const int pairs = Pairs(k);
  for (int g = 0; g * kLanes < rows; ++g) {
    const Mask mask = FirstLanes(rows - g * kLanes);
    const float* column = a + g * kLanes;
    uint16_t* group = out + g * 2 * kLanes;
    for (int q = 0; q < pairs; ++q, column += 2 * lda) {
      const __m512 x0 = _mm512_maskz_loadu_ps(mask, column);
      const __m512 x1 =
          2 * q + 1 < k ? _mm512_maskz_loadu_ps(mask, column + lda) : _mm512_setzero_ps();
      _mm512_storeu_si512(group + q * stride, RoundInterleaved(x0, x1));
    }
  }
}

// PackPairs for Aᵀ, where A is k × m (lda): row r of Aᵀ is A's column r, whose pairs already lie
// side by side, so 16 columns' 16 pairs are rounded and transposed in registers at a time.
void PackPairsTransposed(int rows, int k, const float* a, int64_t lda, uint16_t* out,
                         int64_t stride) {
  const int pairs = Pairs(k);
  for (int g = 0; g * kLanes < rows; ++g) {
    const int group_rows = Min(kLanes, rows - g * kLanes);
    const float* columns = a + g * kLanes * lda;
    for (int q0 = 0; q0 < pairs; q0 += kLanes) {
      __m512i v[kLanes];
#pragma GCC unroll 16
      for (int r = 0; r < kLanes; ++r) {
        v[r] = r < group_rows ? RoundPairs(columns + r * lda + 2 * q0, k - 2 * q0)
                              : _mm512_setzero_si512();
      }
      Transpose16x16(v);
      const int count = Min(kLanes, pairs - q0);
      for (int t = 0; t < count; ++t) {
        _mm512_storeu_si512(out + (q0 + t) * stride + g * 2 * kLanes, v[t]);
      }
    }
  }
}

// Rounds columns [0, cols) of B (k rows, ldb) into bf16 pairs: column j's pair q is the word
// out[j·Pairs(k) + q], the depth past k zero.
void PackColumns(int cols, int k, const float* b, int64_t ldb, uint32_t* out) {
  const int pairs = Pairs(k);
  for (int j = 0; j < cols; ++j, b += ldb, out += pairs) {
    for (int p = 0; p < k; p += 2 * kLanes) {
      _mm512_mask_storeu_epi32(out + p / 2, FirstLanes(pairs - p / 2), RoundPairs(b + p, k - p));
    }
  }
}

// How a tile starts and ends.
enum class Mode { kProduct, kBias, kBiasRelu, kReluMask, kAccumulate };

inline __m512 Load(const float* p, int v, int last, bool masked, Mask mask) {
  return masked && v == last ? _mm512_maskz_loadu_ps(mask, p + v * kLanes)
                             : _mm512_loadu_ps(p + v * kLanes);
}

inline void Store(float* p, int v, int last, bool masked, Mask mask, __m512 x) {
  if (masked && v == last) {
    _mm512_mask_storeu_ps(p + v * kLanes, mask, x);
  } else {
    _mm512_storeu_ps(p + v * kLanes, x);
  }
}

// x where gate > 0, else 0
inline __m512 KeepWherePositive(__m512 x, __m512 gate) {
  return _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(gate, _mm512_setzero_ps(), _CMP_GT_OQ), x);
}

// One tile of C: kVecs vectors of rows (the last one masked when kMasked) by kCols columns, over
// `pairs` depth pairs. A is a panel (kPairStride values a pair). B's pair q of column j is the
// word b[j·ldq + q] (PackColumns' layout) or, with kTransB, b[j + q·ldq] (PackPairs').
template <int kVecs, int kCols, bool kMasked, bool kTransB, Mode kMode>
inline void Tile(int pairs, const uint16_t* a, const uint32_t* b, int64_t ldq, float* c,
                 int64_t ldc, const float* aux, int64_t ldaux, Mask mask) {
  constexpr int kLast = kVecs - 1;
  __m512 acc[kVecs][kCols];
#pragma GCC unroll 16
  for (int v = 0; v < kVecs; ++v) {
    __m512 init = _mm512_setzero_ps();
    if constexpr (kMode == Mode::kBias || kMode == Mode::kBiasRelu) {
      init = Load(aux, v, kLast, kMasked, mask);
    }
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      acc[v][j] = kMode == Mode::kAccumulate ? Load(c + j * ldc, v, kLast, kMasked, mask) : init;
    }
  }
  for (int q = 0; q < pairs; ++q) {
    __m512bh av[kVecs];
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v) {
      av[v] = reinterpret_cast<__m512bh>(_mm512_loadu_si512(a + v * 2 * kLanes));
    }
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      const uint32_t word = kTransB ? b[j] : b[j * ldq];
      const __m512bh bj = reinterpret_cast<__m512bh>(_mm512_set1_epi32(static_cast<int>(word)));
#pragma GCC unroll 16
      for (int v = 0; v < kVecs; ++v) acc[v][j] = _mm512_dpbf16_ps(acc[v][j], av[v], bj);
    }
    a += kPairStride;
    b += kTransB ? ldq : 1;
  }
#pragma GCC unroll 16
  for (int j = 0; j < kCols; ++j) {
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v) {
      __m512 x = acc[v][j];
      if constexpr (kMode == Mode::kBiasRelu) x = KeepWherePositive(x, x);
      if constexpr (kMode == Mode::kReluMask) {
        x = KeepWherePositive(x, Load(aux + j * ldaux, v, kLast, kMasked, mask));
      }
      Store(c + j * ldc, v, kLast, kMasked, mask, x);
    }
  }
}

// The tile of `rest` (1 .. kTileCols − 1) columns, dispatched to its instantiation.
template <int kVecs, bool kMasked, bool kTransB, Mode kMode, int kCols = 1>
inline void RestTile(int rest, int pairs, const uint16_t* a, const uint32_t* b, int64_t ldq,
                     float* c, int64_t ldc, const float* aux, int64_t ldaux, Mask mask) {
  if constexpr (kCols < kTileCols) {
    if (rest == kCols) {
      Tile<kVecs, kCols, kMasked, kTransB, kMode>(pairs, a, b, ldq, c, ldc, aux, ldaux, mask);
    } else {
      RestTile<kVecs, kMasked, kTransB, kMode, kCols + 1>(rest, pairs, a, b, ldq, c, ldc, aux,
                                                          ldaux, mask);
    }
  }
}

// A row block of C (one panel) across n columns, in tiles as even as full width allows (as
// kernels_x86.cc's RowBlock: a narrow tail tile hides too little latency).
template <int kVecs, bool kMasked, bool kTransB, Mode kMode>
void RowBlock(int n, int pairs, const uint16_t* a, const uint32_t* b, int64_t ldq, float* c,
              int64_t ldc, const float* aux, int64_t ldaux, Mask mask) {
  const int64_t b_col = kTransB ? 1 : ldq;
  const int64_t aux_col = kMode == Mode::kReluMask ? ldaux : 0;
  const int tiles = (n + kTileCols - 1) / kTileCols;
  const int narrow = n / tiles, wide_tiles = n % tiles;
  int j = 0;
  for (int t = 0; t < tiles; ++t) {
    const int cols = narrow + (t < wide_tiles ? 1 : 0);
    const uint32_t* bj = b + j * b_col;
    float* cj = c + j * ldc;
    const float* auxj = aux + j * aux_col;
    if (cols == kTileCols) {
      Tile<kVecs, kTileCols, kMasked, kTransB, kMode>(pairs, a, bj, ldq, cj, ldc, auxj, ldaux,
                                                      mask);
    } else {
      RestTile<kVecs, kMasked, kTransB, kMode>(cols, pairs, a, bj, ldq, cj, ldc, auxj, ldaux, mask);
    }
    j += cols;
  }
}

// RowBlock for a panel of `rows` (1 .. kPanelRows) rows.
template <bool kTransB, Mode kMode>
void PanelRows(int rows, int n, int pairs, const uint16_t* a, const uint32_t* b, int64_t ldq,
               float* c, int64_t ldc, const float* aux, int64_t ldaux) {
  const Mask mask = FirstLanes(rows > kLanes ? rows - kLanes : rows);
  if (rows == kPanelRows) {
    RowBlock<2, false, kTransB, kMode>(n, pairs, a, b, ldq, c, ldc, aux, ldaux, mask);
  } else if (rows > kLanes) {
    RowBlock<2, true, kTransB, kMode>(n, pairs, a, b, ldq, c, ldc, aux, ldaux, mask);
  } else if (rows == kLanes) {
    RowBlock<1, false, kTransB, kMode>(n, pairs, a, b, ldq, c, ldc, aux, ldaux, mask);
  } else {
    RowBlock<1, true, kTransB, kMode>(n, pairs, a, b, ldq, c, ldc, aux, ldaux, mask);
  }
}

// C = epilogue(A·B), or of Aᵀ·B with kTransA (A is then k × m), A's panels in `packed` (row i's
// panel at i·2·Pairs(k)): rounded there first when `pack`, read as an earlier call left them
// otherwise. B is rounded in blocks of columns into a stack buffer; within a block, the row
// panels are the outer loop, each reused by every column tile.
template <bool kTransA, Mode kMode>
void GemmPanels(bool pack, int m, int n, int k, const float* a, int lda, uint16_t* packed,
                const float* b, int ldb, float* c, int ldc, const float* aux, int ldaux) {
  alignas(64) uint32_t columns[kColumnWords];
  const int pairs = Pairs(k);
  const int block = Min(n, kColumnWords / pairs);
  for (int j0 = 0; j0 < n; j0 += block) {
    const int cols = Min(block, n - j0);
    PackColumns(cols, k, b + static_cast<int64_t>(j0) * ldb, ldb, columns);
    for (int i = 0; i < m; i += kPanelRows) {
      const int rows = Min(kPanelRows, m - i);
      uint16_t* panel = packed + static_cast<int64_t>(i) * 2 * pairs;
      if (pack && j0 == 0) {
        if (kTransA) {
          PackPairsTransposed(rows, k, a + static_cast<int64_t>(i) * lda, lda, panel, kPairStride);
        } else {
          PackPairs(rows, k, a + i, lda, panel, kPairStride);
        }
      }
      // the bias is per row, the mask per element
      const float* auxi = aux;
      if (kMode == Mode::kBias || kMode == Mode::kBiasRelu) auxi = aux + i;
      if (kMode == Mode::kReluMask) auxi = aux + i + static_cast<int64_t>(j0) * ldaux;
      PanelRows<false, kMode>(rows, cols, pairs, panel, columns, pairs,
                              c + i + static_cast<int64_t>(j0) * ldc, ldc, auxi, ldaux);
    }
  }
}

}  // namespace

void GemmPanels(bool trans_a, bool pack, int m, int n, int k, const float* a, int lda,
                uint16_t* packed, const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                const float* aux, int ldaux) {
#define CHER_NN_BF16_GEMM(mode)                                                                  \
  return trans_a                                                                                 \
             ? GemmPanels<true, mode>(pack, m, n, k, a, lda, packed, b, ldb, c, ldc, aux, ldaux) \
             : GemmPanels<false, mode>(pack, m, n, k, a, lda, packed, b, ldb, c, ldc, aux, ldaux)
  switch (epilogue) {
    case Epilogue::kNone:
      CHER_NN_BF16_GEMM(Mode::kProduct);
    case Epilogue::kBias:
      CHER_NN_BF16_GEMM(Mode::kBias);
    case Epilogue::kBiasRelu:
      CHER_NN_BF16_GEMM(Mode::kBiasRelu);
    case Epilogue::kReluMask:
      CHER_NN_BF16_GEMM(Mode::kReluMask);
  }
#undef CHER_NN_BF16_GEMM
}

void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc) {
  // B (n × k, ldb, read as Bᵀ) is rounded pass by pass into columns[q·ldq + j]; A's panel of a
  // pass (kPassDepth / 2 pairs of 32 rows) into `panel`
  alignas(64) uint32_t columns[kColumnWords];
  alignas(64) uint16_t panel[kPassDepth / 2 * kPairStride];
  for (int p = 0; p < k; p += kPassDepth) {
    const int depth = Min(kPassDepth, k - p), pairs = Pairs(depth);
    const int block = Min(n, kColumnWords / pairs / kLanes * kLanes);
    for (int j0 = 0; j0 < n; j0 += block) {
      const int cols = Min(block, n - j0);
      const int ldq = (cols + kLanes - 1) / kLanes * kLanes;
      PackPairs(cols, depth, b + j0 + static_cast<int64_t>(p) * ldb, ldb,
                reinterpret_cast<uint16_t*>(columns), 2 * ldq);
      for (int i = 0; i < m; i += kPanelRows) {
        const int rows = Min(kPanelRows, m - i);
        PackPairs(rows, depth, a + i + static_cast<int64_t>(p) * lda, lda, panel, kPairStride);
        PanelRows<true, Mode::kAccumulate>(rows, cols, pairs, panel, columns, ldq,
                                           c + i + static_cast<int64_t>(j0) * ldc, ldc, nullptr, 0);
      }
    }
  }
}

}  // namespace cher::nn::internal::bf16
