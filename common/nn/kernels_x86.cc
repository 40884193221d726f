// x86 SIMD kernels: register-blocked products that read B in place, copy each row panel of A into
// a contiguous stack buffer, and apply bias, ReLU or the ReLU mask while a tile is still in
// registers. One template over a vector type serves AVX2 + FMA (8 lanes, tiles of 16 × 6) and,
// where the compiler targets it, AVX-512 (16 lanes, tiles of 32 × 12).
//
// The default build compiles this file twice (common/nn/CMakeLists.txt): as the kernel set
// `base` with the build's flags, and as `avx512` for x86-64-v4; kernels.cc picks one at run time.
// Both copies live in one binary, so this file calls nothing with external linkage from a
// header (no standard-library templates): the linker keeps one copy of such a function, which
// might be the AVX-512 one, and an AVX2-only CPU would then fault on it.

#include "common/nn/kernels_x86_tiles.h"

#if CHER_NN_AVX2

namespace cher::nn::internal::CHER_NN_KERNEL_SET {
namespace {

// out[0..8, 0..8] = in[0..8, 0..8]ᵀ in AVX registers.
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

// Depth up to which a row panel of A is first copied into a contiguous stack buffer.
constexpr int kMaxPackDepth = 1024;

// Copies rows [0, rows) of A (rows ≤ kPanelRows, k columns, lda) into `panel` as k consecutive
// groups of kPanelRows floats (rows past `rows` are left as they are: the kernels mask them).
void PackPanel(int rows, int k, const float* a, int lda, float* panel) {
  if (rows == kPanelRows) {
    for (int p = 0; p < k; ++p, a += lda, panel += kPanelRows) {
      Isa::Store(panel, Isa::Load(a));
      Isa::Store(panel + kLanes, Isa::Load(a + kLanes));
    }
  } else {
    for (int p = 0; p < k; ++p, a += lda, panel += kPanelRows) {
      for (int r = 0; r < rows; ++r) panel[r] = a[r];
    }
  }
}

// Like PackPanel for Aᵀ where A is k × m (lda): the panel holds Aᵀ's rows [i0, i0 + rows), i.e.
// A's columns, transposed 8 × 8 at a time in registers.
void PackPanelTransposed(int rows, int k, const float* a, int lda, float* panel) {
  int r = 0;
  for (; r + 8 <= rows; r += 8) {
    int p = 0;
    for (; p + 8 <= k; p += 8) {
      Transpose8x8(a + p + static_cast<int64_t>(r) * lda, lda, panel + p * kPanelRows + r,
                   kPanelRows);
    }
    for (; p < k; ++p) {
      for (int c = r; c < r + 8; ++c)
        panel[p * kPanelRows + c] = a[p + static_cast<int64_t>(c) * lda];
    }
  }
  for (; r < rows; ++r) {
    for (int p = 0; p < k; ++p) panel[p * kPanelRows + r] = a[p + static_cast<int64_t>(r) * lda];
  }
}

// Where Gemm's row panels of A come from: packed into a stack buffer as it goes (kStack), packed
// into the caller's `packed` buffer as it goes (kStore), or read from there, as an earlier kStore
// call left them (kPacked). In `packed` the panel of rows [i, i + kPanelRows) starts at i·k.
enum class Panels { kStack, kStore, kPacked };

// The whole product: row blocks of kPanelRows (the last one possibly one vector or ragged). Row
// blocks are the outer loop so that A's panel is reused by every column tile; it is packed
// first, since read in place with a power-of-two lda its lines fall into a few cache sets and
// keep leaving L1 (measured: 10–40 % slower). With kTransA the product is Aᵀ·B (A is k × m)
// and A is always packed, transposed: on the stack, the caller ensures k ≤ kMaxPackDepth.
template <bool kTransB, Mode kMode, bool kTransA = false, Panels kPanels = Panels::kStack>
void Gemm(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
          const float* aux, int ldaux, float* packed = nullptr) {
  alignas(64) float stack[kPanels == Panels::kStack ? kPanelRows * kMaxPackDepth : 1];
  const bool pack = kTransA || kPanels != Panels::kStack || k <= kMaxPackDepth;
  for (int i = 0; i < m; i += kPanelRows) {
    const int rows = Min(kPanelRows, m - i);
    const float* ai = a + i;
    int ldai = lda;
    if (pack) {
      float* panel = kPanels == Panels::kStack ? stack : packed + static_cast<int64_t>(i) * k;
      if constexpr (kPanels != Panels::kPacked) {
        if (kTransA) {
          PackPanelTransposed(rows, k, a + static_cast<int64_t>(i) * lda, lda, panel);
        } else {
          PackPanel(rows, k, ai, lda, panel);
        }
      }
      ai = panel;
      ldai = kPanelRows;
    }
    float* ci = c + i;
    // the bias is per row, the mask per element: both start at row i
    const float* auxi = kMode == Mode::kProduct || kMode == Mode::kAccumulate ? aux : aux + i;
    const Mask mask = Isa::FirstLanes(rows > kLanes ? rows - kLanes : rows);
    if (rows == kPanelRows) {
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

void GemmTN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  if (k > kMaxPackDepth) {
    // too deep for a stack panel (deeper than any layer cher uses): dot products of A's and B's
    // columns, one element at a time
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < m; ++i) {
        const float* ai = a + static_cast<int64_t>(i) * lda;
        const float* bj = b + static_cast<int64_t>(j) * ldb;
        V sum = Isa::Zero();
        int p = 0;
        for (; p + kLanes <= k; p += kLanes)
          sum = Isa::Fma(Isa::Load(ai + p), Isa::Load(bj + p), sum);
        alignas(64) float lanes[kLanes];
        Isa::Store(lanes, sum);
        float total = 0.0f;
        for (int l = 0; l < kLanes; ++l) total += lanes[l];
        for (; p < k; ++p) total += ai[p] * bj[p];
        float& out = c[i + static_cast<int64_t>(j) * ldc];
        switch (epilogue) {
          case Epilogue::kNone:
            out = total;
            break;
          case Epilogue::kBias:
            out = total + aux[i];
            break;
          case Epilogue::kBiasRelu:
            out = total + aux[i] > 0.0f ? total + aux[i] : 0.0f;
            break;
          case Epilogue::kReluMask:
            out = aux[i + static_cast<int64_t>(j) * ldaux] > 0.0f ? total : 0.0f;
            break;
        }
      }
    }
    return;
  }
  switch (epilogue) {
    case Epilogue::kNone:
      return Gemm<false, Mode::kProduct, true>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
    case Epilogue::kBias:
      return Gemm<false, Mode::kBias, true>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
    case Epilogue::kBiasRelu:
      return Gemm<false, Mode::kBiasRelu, true>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
    case Epilogue::kReluMask:
      return Gemm<false, Mode::kReluMask, true>(m, n, k, a, lda, b, ldb, c, ldc, aux, ldaux);
  }
}

// GemmNN or GemmTN (kTransA) keeping A's panels in `packed` (kStore when `pack`, else kPacked).
template <bool kTransA>
void GemmKeepingPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                       const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                       const float* aux, int ldaux) {
#define CHER_NN_GEMM_PANELS(mode)                                                                 \
  return pack ? Gemm<false, mode, kTransA, Panels::kStore>(m, n, k, a, lda, b, ldb, c, ldc, aux,  \
                                                           ldaux, packed)                         \
              : Gemm<false, mode, kTransA, Panels::kPacked>(m, n, k, a, lda, b, ldb, c, ldc, aux, \
                                                            ldaux, packed)
  switch (epilogue) {
    case Epilogue::kNone:
      CHER_NN_GEMM_PANELS(Mode::kProduct);
    case Epilogue::kBias:
      CHER_NN_GEMM_PANELS(Mode::kBias);
    case Epilogue::kBiasRelu:
      CHER_NN_GEMM_PANELS(Mode::kBiasRelu);
    case Epilogue::kReluMask:
      CHER_NN_GEMM_PANELS(Mode::kReluMask);
  }
#undef CHER_NN_GEMM_PANELS
}

void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc) {
  for (int p = 0; p < k; p += kAccumulateDepth) {
    Gemm<true, Mode::kAccumulate>(m, n, Min(kAccumulateDepth, k - p),
                                  a + static_cast<int64_t>(p) * lda, lda,
                                  b + static_cast<int64_t>(p) * ldb, ldb, c, ldc, nullptr, 0);
  }
}

void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu,
          float* y) {
  // 8 vectors of rows at a time keep eight independent accumulators in flight; then one vector
  // at a time (two chains over even and odd p), the last one masked
  constexpr int kBlock = 8 * kLanes;
  int i = 0;
  for (; i + kBlock <= m; i += kBlock) {
    V acc[8];
#pragma GCC unroll 8
    for (int v = 0; v < 8; ++v) acc[v] = Isa::Load(bias + i + v * kLanes);
    const float* wp = w + i;
    for (int p = 0; p < k; ++p, wp += ldw) {
      const V xp = Isa::Broadcast(x + p);
#pragma GCC unroll 8
      for (int v = 0; v < 8; ++v) acc[v] = Isa::Fma(Isa::Load(wp + v * kLanes), xp, acc[v]);
    }
#pragma GCC unroll 8
    for (int v = 0; v < 8; ++v) Isa::Store(y + i + v * kLanes, relu ? Isa::Relu(acc[v]) : acc[v]);
  }
  for (; i < m; i += kLanes) {
    const Mask mask = Isa::FirstLanes(Min(kLanes, m - i));
    V even = Isa::LoadMasked(bias + i, mask), odd = Isa::Zero();
    const float* wp = w + i;
    int p = 0;
    for (; p + 1 < k; p += 2, wp += 2 * static_cast<int64_t>(ldw)) {
      even = Isa::Fma(Isa::LoadMasked(wp, mask), Isa::Broadcast(x + p), even);
      odd = Isa::Fma(Isa::LoadMasked(wp + ldw, mask), Isa::Broadcast(x + p + 1), odd);
    }
    if (p < k) even = Isa::Fma(Isa::LoadMasked(wp, mask), Isa::Broadcast(x + p), even);
    const V sum = Isa::Add(even, odd);
    Isa::StoreMasked(y + i, mask, relu ? Isa::Relu(sum) : sum);
  }
}

void GemmNNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                  const float* b, int ldb, float* c, int ldc, Epilogue epilogue, const float* aux,
                  int ldaux) {
  GemmKeepingPanels<false>(pack, m, n, k, a, lda, packed, b, ldb, c, ldc, epilogue, aux, ldaux);
}

void GemmTNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                  const float* b, int ldb, float* c, int ldc, Epilogue epilogue, const float* aux,
                  int ldaux) {
  GemmKeepingPanels<true>(pack, m, n, k, a, lda, packed, b, ldb, c, ldc, epilogue, aux, ldaux);
}

const char* Name() { return Isa::kName; }

}  // namespace cher::nn::internal::CHER_NN_KERNEL_SET

#endif  // CHER_NN_AVX2
