// The x86 products over a convolution's patches read in place (kernels.h: GemmPatches,
// GemmPatchesNTAccumulate): the tiles of kernels_x86_tiles.h with B, or A's panels, taken from
// the patches of a zero-padded image instead of an im2col matrix, the same operations in the same
// order. Compiled once per kernel set, as kernels_x86.cc is, and under the same rule.
#include "common/nn/kernels_x86_tiles.h"

#if CHER_NN_AVX2

namespace cher::nn::internal::CHER_NN_KERNEL_SET {
namespace {

// One tile of a product over a convolution's patches (GemmPatches): kVecs vectors of rows by
// kCols columns, column j's patch starting at col[j]. The same operations in the same order as
// Tile's over the im2col matrix, so the same bits.
template <int kVecs, int kCols, bool kMasked, Mode kMode>
inline void PatchTile(const float* a, int lda, const float* const* col, const PatchLayout& layout,
                      float* c, int ldc, const float* aux, Mask mask) {
  static_assert(kMode == Mode::kProduct || kMode == Mode::kBias || kMode == Mode::kBiasRelu);
  constexpr int kLast = kVecs - 1;
  V acc[kVecs][kCols];
#pragma GCC unroll 16
  for (int v = 0; v < kVecs; ++v) {
    V init = Isa::Zero();
    if constexpr (kMode != Mode::kProduct) init = LoadLane<kMasked>(aux, v, kLast, mask);
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) acc[v][j] = init;
  }
  for (int y = 0; y < layout.runs; ++y) {
    const int64_t row = layout.row_stride * y;
    const float* b[kCols];
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) b[j] = col[j] + row;
    for (int r = 0; r < layout.run; ++r, a += lda) {
      V av[kVecs];
#pragma GCC unroll 16
      for (int v = 0; v < kVecs; ++v) av[v] = LoadLane<kMasked>(a, v, kLast, mask);
#pragma GCC unroll 16
      for (int j = 0; j < kCols; ++j) {
        const V bj = Isa::Broadcast(b[j] + r);
#pragma GCC unroll 16
        for (int v = 0; v < kVecs; ++v) acc[v][j] = Isa::Fma(av[v], bj, acc[v][j]);
      }
    }
  }
#pragma GCC unroll 16
  for (int j = 0; j < kCols; ++j) {
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v) {
      V x = acc[v][j];
      if constexpr (kMode == Mode::kBiasRelu) x = Isa::Relu(x);
      StoreLane<kMasked>(c + static_cast<int64_t>(j) * ldc, v, kLast, mask, x);
    }
  }
}

// The remainder patch tile of `rest` (1 .. kTileCols − 1) columns.
template <int kVecs, bool kMasked, Mode kMode, int kCols = 1>
inline void RestPatchTile(int rest, const float* a, int lda, const float* const* col,
                          const PatchLayout& layout, float* c, int ldc, const float* aux,
                          Mask mask) {
  if constexpr (kCols < kTileCols) {
    if (rest == kCols) {
      PatchTile<kVecs, kCols, kMasked, kMode>(a, lda, col, layout, c, ldc, aux, mask);
    } else {
      RestPatchTile<kVecs, kMasked, kMode, kCols + 1>(rest, a, lda, col, layout, c, ldc, aux, mask);
    }
  }
}

// A row block of a patch product across all n columns, in RowBlock's balanced tiles.
template <int kVecs, bool kMasked, Mode kMode>
void PatchRowBlock(int n, const float* a, int lda, const float* input, const PatchLayout& layout,
                   float* c, int ldc, const float* aux, Mask mask) {
  const int tiles = (n + kTileCols - 1) / kTileCols;
  const int narrow = n / tiles, wide_tiles = n % tiles;
  const float* col[kTileCols];
  int j = 0;
  for (int t = 0; t < tiles; ++t) {
    const int cols = narrow + (t < wide_tiles ? 1 : 0);
    for (int q = 0; q < cols; ++q) col[q] = input + layout.Start(j + q);
    float* cj = c + j * static_cast<int64_t>(ldc);
    if (cols == kTileCols) {
      PatchTile<kVecs, kTileCols, kMasked, kMode>(a, lda, col, layout, cj, ldc, aux, mask);
    } else {
      RestPatchTile<kVecs, kMasked, kMode>(cols, a, lda, col, layout, cj, ldc, aux, mask);
    }
    j += cols;
  }
}

// The whole patch product: row blocks of kPanelRows, A read in place (a convolution's weights
// are a few KiB, read down their columns).
template <Mode kMode>
void PatchGemm(int m, int n, const float* a, int lda, const float* input, const PatchLayout& layout,
               float* c, int ldc, const float* aux) {
  for (int i = 0; i < m; i += kPanelRows) {
    const int rows = Min(kPanelRows, m - i);
    const float* auxi = kMode == Mode::kProduct ? aux : aux + i;
    const Mask mask = Isa::FirstLanes(rows > kLanes ? rows - kLanes : rows);
    if (rows == kPanelRows) {
      PatchRowBlock<2, false, kMode>(n, a + i, lda, input, layout, c + i, ldc, auxi, mask);
    } else if (rows > kLanes) {
      PatchRowBlock<2, true, kMode>(n, a + i, lda, input, layout, c + i, ldc, auxi, mask);
    } else if (rows == kLanes) {
      PatchRowBlock<1, false, kMode>(n, a + i, lda, input, layout, c + i, ldc, auxi, mask);
    } else {
      PatchRowBlock<1, true, kMode>(n, a + i, lda, input, layout, c + i, ldc, auxi, mask);
    }
  }
}

// Rows [first, first + rows) of the patch at `patch`, in depth order, into dst.
inline void CopyPatchRows(const float* patch, const PatchLayout& layout, int first, int rows,
                          float* dst) {
  const int end = first + rows;
  int y = first / layout.run, x = first % layout.run;
  for (int r = first; r < end; ++y, x = 0) {
    const int count = Min(layout.run - x, end - r);
    const float* src = patch + layout.row_stride * y + x;
    // whole vectors, then the rest (a masked store of the rest measured slower on this CPU)
    int i = 0;
    for (; i + kLanes <= count; i += kLanes) Isa::Store(dst + i, Isa::Load(src + i));
    for (; i < count; ++i) dst[i] = src[i];
    dst += count;
    r += count;
  }
}

}  // namespace

void GemmPatches(int m, int n, const float* a, int lda, const float* input,
                 const PatchLayout& layout, float* c, int ldc, Epilogue epilogue,
                 const float* aux) {
  switch (epilogue) {
    case Epilogue::kNone:
      return PatchGemm<Mode::kProduct>(m, n, a, lda, input, layout, c, ldc, aux);
    case Epilogue::kBias:
      return PatchGemm<Mode::kBias>(m, n, a, lda, input, layout, c, ldc, aux);
    case Epilogue::kBiasRelu:
      return PatchGemm<Mode::kBiasRelu>(m, n, a, lda, input, layout, c, ldc, aux);
    case Epilogue::kReluMask:
      return;  // not a patch product's (kernels.cc refuses it)
  }
}

void GemmPatchesNTAccumulate(int first, int m, int n, int k, const float* input,
                             const PatchLayout& layout, const float* b, int ldb, float* c,
                             int ldc) {
  // GemmNTAccumulate's passes and row panels, each panel copied from the patches instead of
  // from the im2col matrix: the same operands in the same order
  alignas(64) float panel[kPanelRows * kAccumulateDepth];
  const float* patches[kAccumulateDepth];  // a pass's patches, found once for all its panels
  for (int p = 0; p < k; p += kAccumulateDepth) {
    const int depth = Min(kAccumulateDepth, k - p);
    const float* bp = b + static_cast<int64_t>(p) * ldb;
    for (int q = 0; q < depth; ++q) patches[q] = input + layout.Start(p + q);
    for (int i = 0; i < m; i += kPanelRows) {
      const int rows = Min(kPanelRows, m - i);
      for (int q = 0; q < depth; ++q) {
        CopyPatchRows(patches[q], layout, first + i, rows, panel + q * kPanelRows);
      }
      const Mask mask = Isa::FirstLanes(rows > kLanes ? rows - kLanes : rows);
      float* ci = c + i;
      if (rows == kPanelRows) {
        RowBlock<2, false, true, Mode::kAccumulate>(n, depth, panel, kPanelRows, bp, ldb, ci, ldc,
                                                    nullptr, 0, mask);
      } else if (rows > kLanes) {
        RowBlock<2, true, true, Mode::kAccumulate>(n, depth, panel, kPanelRows, bp, ldb, ci, ldc,
                                                   nullptr, 0, mask);
      } else if (rows == kLanes) {
        RowBlock<1, false, true, Mode::kAccumulate>(n, depth, panel, kPanelRows, bp, ldb, ci, ldc,
                                                    nullptr, 0, mask);
      } else {
        RowBlock<1, true, true, Mode::kAccumulate>(n, depth, panel, kPanelRows, bp, ldb, ci, ldc,
                                                   nullptr, 0, mask);
      }
    }
  }
}

}  // namespace cher::nn::internal::CHER_NN_KERNEL_SET

#endif  // CHER_NN_AVX2
