// AVX2 + FMA kernels: register-blocked products that read both operands in place (no packing,
// no scratch memory) and apply bias, ReLU or the ReLU mask while the tile is still in registers.
#include "common/nn/kernels.h"

#if CHER_NN_AVX2

#include <immintrin.h>

#include <algorithm>
#include <cstdint>

namespace cher::nn::internal {
namespace {

constexpr int kLanes = 8;  // floats per __m256
constexpr int kTileCols = 6;

// A lane mask of the first `rows` (1..8) lanes, for loads and stores at the end of a column.
__m256i FirstLanes(int rows) {
  alignas(32) static const int32_t kTable[16] = {-1, -1, -1, -1, -1, -1, -1, -1,
                                                 0,  0,  0,  0,  0,  0,  0,  0};
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kTable + 8 - rows));
}

// Loads vector `v` of a tile column; the last one through `mask` when the tile is ragged.
template <bool kMasked>
inline __m256 LoadLane(const float* p, int v, int last, __m256i mask) {
  if (kMasked && v == last) return _mm256_maskload_ps(p + v * kLanes, mask);
  return _mm256_loadu_ps(p + v * kLanes);
}

template <bool kMasked>
inline void StoreLane(float* p, int v, int last, __m256i mask, __m256 x) {
  if (kMasked && v == last) {
    _mm256_maskstore_ps(p + v * kLanes, mask, x);
  } else {
    _mm256_storeu_ps(p + v * kLanes, x);
  }
}

// How a tile starts and ends.
enum class Mode { kProduct, kBias, kBiasRelu, kReluMask, kAccumulate };

// One tile of C: kVecs·8 rows (the last vector masked when kMasked) by kCols columns, over the
// whole depth k. A is read down its columns (stride lda per step of k). B's element (p, j) is
// b[p + j·ldb] (NN) or b[j + p·ldb] (kTransB, the NT product).
template <int kVecs, int kCols, bool kMasked, bool kTransB, Mode kMode>
inline void Tile(int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
                 const float* aux, int ldaux, __m256i mask) {
  constexpr int kLast = kVecs - 1;
  __m256 acc[kVecs][kCols];
  // start from zero, the bias, or C itself
#pragma GCC unroll 16
  for (int v = 0; v < kVecs; ++v) {
    __m256 init = _mm256_setzero_ps();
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
    __m256 av[kVecs];
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v) av[v] = LoadLane<kMasked>(a, v, kLast, mask);
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      const __m256 bj = _mm256_broadcast_ss(kTransB ? b + j : b + static_cast<int64_t>(j) * ldb);
#pragma GCC unroll 16
      for (int v = 0; v < kVecs; ++v) acc[v][j] = _mm256_fmadd_ps(av[v], bj, acc[v][j]);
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
      __m256 x = acc[v][j];
      if constexpr (kMode == Mode::kBiasRelu) x = _mm256_max_ps(x, _mm256_setzero_ps());
      if constexpr (kMode == Mode::kReluMask) {
        const __m256 m = LoadLane<kMasked>(aux + static_cast<int64_t>(j) * ldaux, v, kLast, mask);
        x = _mm256_and_ps(x, _mm256_cmp_ps(m, _mm256_setzero_ps(), _CMP_GT_OQ));
      }
      StoreLane<kMasked>(cj, v, kLast, mask, x);
    }
  }
}

// A row block of C (up to 16 rows) across all n columns, in tiles of kTileCols.
template <int kVecs, bool kMasked, bool kTransB, Mode kMode>
void RowBlock(int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
              const float* aux, int ldaux, __m256i mask) {
  // B's column j starts at b + j·ldb (NN) or b + j (NT)
  const int64_t b_col = kTransB ? 1 : ldb;
  int j = 0;
  for (; j + kTileCols <= n; j += kTileCols) {
    const float* tile_aux = kMode == Mode::kReluMask ? aux + j * static_cast<int64_t>(ldaux) : aux;
    Tile<kVecs, kTileCols, kMasked, kTransB, kMode>(k, a, lda, b + j * b_col, ldb,
                                                    c + j * static_cast<int64_t>(ldc), ldc,
                                                    tile_aux, ldaux, mask);
  }
  const int rest = n - j;
  if (rest == 0) return;
  const float* tile_aux = kMode == Mode::kReluMask ? aux + j * static_cast<int64_t>(ldaux) : aux;
  const float* bj = b + j * b_col;
  float* cj = c + j * static_cast<int64_t>(ldc);
  switch (rest) {
#define CHER_NN_REST(R)                                                                          \
  case R:                                                                                        \
    Tile<kVecs, R, kMasked, kTransB, kMode>(k, a, lda, bj, ldb, cj, ldc, tile_aux, ldaux, mask); \
    break;
    CHER_NN_REST(1)
    CHER_NN_REST(2)
    CHER_NN_REST(3)
    CHER_NN_REST(4)
    CHER_NN_REST(5)
#undef CHER_NN_REST
  }
}

// Depth up to which a row panel of A is first copied into a contiguous stack buffer.
constexpr int kMaxPackDepth = 1024;

// Copies rows [0, rows) of A (rows ≤ 16, k columns, lda) into `panel` as k consecutive groups of
// 16 floats (rows past `rows` left as they are: the kernels mask them).
void PackPanel(int rows, int k, const float* a, int lda, float* panel) {
  if (rows == 2 * kLanes) {
    for (int p = 0; p < k; ++p, a += lda, panel += 2 * kLanes) {
      _mm256_store_ps(panel, _mm256_loadu_ps(a));
      _mm256_store_ps(panel + kLanes, _mm256_loadu_ps(a + kLanes));
    }
  } else {
    for (int p = 0; p < k; ++p, a += lda, panel += 2 * kLanes) {
      for (int r = 0; r < rows; ++r) panel[r] = a[r];
    }
  }
}

// The whole product: row blocks of 16 (the last one possibly 8 or ragged). Row blocks are the
// outer loop so that A's 16-row panel is reused by every column tile; it is packed first, since
// read in place with a power-of-two lda its lines fall into a few cache sets and keep leaving L1.
template <bool kTransB, Mode kMode>
void Gemm(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
          const float* aux, int ldaux) {
  alignas(64) float panel[2 * kLanes * kMaxPackDepth];
  const bool pack = k <= kMaxPackDepth;
  for (int i = 0; i < m; i += 2 * kLanes) {
    const int rows = std::min(2 * kLanes, m - i);
    const float* ai = a + i;
    int ldai = lda;
    if (pack) {
      PackPanel(rows, k, ai, lda, panel);
      ai = panel;
      ldai = 2 * kLanes;
    }
    float* ci = c + i;
    // the bias is per row, the mask per element
    const float* auxi = kMode == Mode::kBias || kMode == Mode::kBiasRelu || kMode == Mode::kReluMask
                            ? aux + i
                            : aux;
    const __m256i mask = FirstLanes(rows > kLanes ? rows - kLanes : rows);
    if (rows == 2 * kLanes) {
      RowBlock<2, false, kTransB, kMode>(n, k, ai, ldai, b, ldb, ci, ldc, auxi, ldaux, mask);
    } else if (rows > kLanes) {
      RowBlock<2, true, kTransB, kMode>(n, k, ai, ldai, b, ldb, ci, ldc, auxi, ldaux, mask);
    } else if (rows == kLanes) {
      RowBlock<1, false, kTransB, kMode>(n, k, ai, ldai, b, ldb, ci, ldc, auxi, ldaux, mask);
    } else {
      RowBlock<1, true, kTransB, kMode>(n, k, ai, ldai, b, ldb, ci, ldc, auxi, ldaux, mask);
    }
  }
}

}  // namespace

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  switch (epilogue) {
    case Epilogue::kNone:
      return Gemm<false, Mode::kProduct>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
    case Epilogue::kBias:
      return Gemm<false, Mode::kBias>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
    case Epilogue::kBiasRelu:
      return Gemm<false, Mode::kBiasRelu>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
    case Epilogue::kReluMask:
      return Gemm<false, Mode::kReluMask>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
  }
}

void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc) {
  Gemm<true, Mode::kAccumulate>(m, n, k, a, lda, b, ldb, c, ldc, nullptr, 0);
}

void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu,
          float* y) {
  // 64 rows at a time keep eight independent accumulators in flight; then 8 at a time, then a
  // masked remainder
  constexpr int kBlock = 8 * kLanes;
  int i = 0;
  for (; i + kBlock <= m; i += kBlock) {
    __m256 acc[8];
#pragma GCC unroll 8
    for (int v = 0; v < 8; ++v) acc[v] = _mm256_loadu_ps(bias + i + v * kLanes);
    const float* wp = w + i;
    for (int p = 0; p < k; ++p, wp += ldw) {
      const __m256 xp = _mm256_broadcast_ss(x + p);
#pragma GCC unroll 8
      for (int v = 0; v < 8; ++v) {
        acc[v] = _mm256_fmadd_ps(_mm256_loadu_ps(wp + v * kLanes), xp, acc[v]);
      }
    }
#pragma GCC unroll 8
    for (int v = 0; v < 8; ++v) {
      if (relu) acc[v] = _mm256_max_ps(acc[v], _mm256_setzero_ps());
      _mm256_storeu_ps(y + i + v * kLanes, acc[v]);
    }
  }
  for (; i < m; i += kLanes) {
    const int rows = std::min(kLanes, m - i);
    const __m256i mask = FirstLanes(rows);
    // two chains over even and odd p halve the FMA latency the tail waits on
    __m256 even = _mm256_maskload_ps(bias + i, mask), odd = _mm256_setzero_ps();
    const float* wp = w + i;
    int p = 0;
    for (; p + 1 < k; p += 2, wp += 2 * static_cast<int64_t>(ldw)) {
      even = _mm256_fmadd_ps(_mm256_maskload_ps(wp, mask), _mm256_broadcast_ss(x + p), even);
      odd =
          _mm256_fmadd_ps(_mm256_maskload_ps(wp + ldw, mask), _mm256_broadcast_ss(x + p + 1), odd);
    }
    if (p < k) {
      even = _mm256_fmadd_ps(_mm256_maskload_ps(wp, mask), _mm256_broadcast_ss(x + p), even);
    }
    __m256 sum = _mm256_add_ps(even, odd);
    if (relu) sum = _mm256_max_ps(sum, _mm256_setzero_ps());
    _mm256_maskstore_ps(y + i, mask, sum);
  }
}

namespace {

// out[0..8, 0..8] = in[0..8, 0..8]ᵀ in registers.
inline void Transpose8x8(const float* in, int64_t ldin, float* out, int64_t ldout) {
  __m256 r[8];
#pragma GCC unroll 8
  for (int c = 0; c < 8; ++c) r[c] = _mm256_loadu_ps(in + c * ldin);
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  _mm256_storeu_ps(out + 0 * ldout, _mm256_permute2f128_ps(u0, u4, 0x20));
  _mm256_storeu_ps(out + 1 * ldout, _mm256_permute2f128_ps(u1, u5, 0x20));
  _mm256_storeu_ps(out + 2 * ldout, _mm256_permute2f128_ps(u2, u6, 0x20));
  _mm256_storeu_ps(out + 3 * ldout, _mm256_permute2f128_ps(u3, u7, 0x20));
  _mm256_storeu_ps(out + 4 * ldout, _mm256_permute2f128_ps(u0, u4, 0x31));
  _mm256_storeu_ps(out + 5 * ldout, _mm256_permute2f128_ps(u1, u5, 0x31));
  _mm256_storeu_ps(out + 6 * ldout, _mm256_permute2f128_ps(u2, u6, 0x31));
  _mm256_storeu_ps(out + 7 * ldout, _mm256_permute2f128_ps(u3, u7, 0x31));
}

}  // namespace

void Transpose(int m, int n, const float* in, int ldin, float* out, int ldout) {
  // Bands of 16 rows of `in` (whole cache lines) walked along its columns: the reads use every
  // byte of a line they fetch and the writes are 16 sequential streams. (Walking the other way
  // with power-of-two strides thrashes a few cache sets: 8× slower at 256 × 256.)
  int i = 0;
  for (; i + 2 * kLanes <= m; i += 2 * kLanes) {
    int j = 0;
    for (; j + kLanes <= n; j += kLanes) {
      const float* src = in + i + static_cast<int64_t>(j) * ldin;
      float* dst = out + j + static_cast<int64_t>(i) * ldout;
      Transpose8x8(src, ldin, dst, ldout);
      Transpose8x8(src + kLanes, ldin, dst + kLanes * static_cast<int64_t>(ldout), ldout);
    }
    for (; j < n; ++j) {
      for (int r = i; r < i + 2 * kLanes; ++r) {
        out[j + static_cast<int64_t>(r) * ldout] = in[r + static_cast<int64_t>(j) * ldin];
      }
    }
  }
  for (; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      out[j + static_cast<int64_t>(i) * ldout] = in[i + static_cast<int64_t>(j) * ldin];
    }
  }
}

const char* KernelVariant() { return "avx2-fma"; }

}  // namespace cher::nn::internal

#endif  // CHER_NN_AVX2
