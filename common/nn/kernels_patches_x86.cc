// The x86 products over a convolution's patches read in place (kernels.h: GemmPatches,
// GemmPatchesNTAccumulate): the tiles of kernels_x86_tiles.h with B taken from the patches of a
// zero-padded image instead of an im2col matrix, and the weight gradient's tiles loading their
// rows from there too, the same operations on each element in the same order. Compiled once per
// kernel set, as kernels_x86.cc is, and under the same rule.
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

// One vector of a patch: `mask`'s lanes of consecutive rows inside one kernel row, `offset`
// floats from the patch's start, and `row`, its first row's place in C.
struct RunVector {
  int64_t offset = 0;
  int row = 0;
  Mask mask{};
};

// How many run vectors a weight-gradient tile holds and how many of C's columns (filters): the
// most accumulators that leave registers for the vectors and a broadcast.
constexpr int kGradVecs = kLanes == 16 ? 3 : 2;
constexpr int kGradCols = kLanes == 16 ? 8 : 4;

// C's kVecs run vectors by kCols columns += the patches' rows · B's, over `depth` patches
// (patches[q] is output position q's) and B's columns b[j + q·ldb]. Every element starts from C
// and adds its products in the order of q, as Tile's kAccumulate does over an im2col panel, so
// the same bits, with each vector loaded from the padded image where it lies.
template <int kVecs, int kCols>
inline void PatchGradTile(int depth, const float* const* patches, const RunVector* vecs,
                          const float* b, int ldb, float* c, int ldc) {
  V acc[kVecs][kCols];
#pragma GCC unroll 16
  for (int v = 0; v < kVecs; ++v) {
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      acc[v][j] = Isa::LoadMasked(c + vecs[v].row + static_cast<int64_t>(j) * ldc, vecs[v].mask);
    }
  }
  for (int q = 0; q < depth; ++q, b += ldb) {
    V av[kVecs];
#pragma GCC unroll 16
    for (int v = 0; v < kVecs; ++v)
      av[v] = Isa::LoadMasked(patches[q] + vecs[v].offset, vecs[v].mask);
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      const V bj = Isa::Broadcast(b + j);
#pragma GCC unroll 16
      for (int v = 0; v < kVecs; ++v) acc[v][j] = Isa::Fma(av[v], bj, acc[v][j]);
    }
  }
#pragma GCC unroll 16
  for (int v = 0; v < kVecs; ++v) {
#pragma GCC unroll 16
    for (int j = 0; j < kCols; ++j) {
      Isa::StoreMasked(c + vecs[v].row + static_cast<int64_t>(j) * ldc, vecs[v].mask, acc[v][j]);
    }
  }
}

// PatchGradTile with `cols` (1 .. kGradCols) columns, dispatched to its instantiation.
template <int kVecs, int kCols = 1>
inline void PatchGradTileOf(int cols, int depth, const float* const* patches, const RunVector* vecs,
                            const float* b, int ldb, float* c, int ldc) {
  if constexpr (kCols <= kGradCols) {
    if (cols == kCols) {
      PatchGradTile<kVecs, kCols>(depth, patches, vecs, b, ldb, c, ldc);
    } else {
      PatchGradTileOf<kVecs, kCols + 1>(cols, depth, patches, vecs, b, ldb, c, ldc);
    }
  }
}

// The vectors of one pass's tiles across all n columns, in tiles as equal as kGradCols allows.
template <int kVecs>
void PatchGradRowBlock(int n, int depth, const float* const* patches, const RunVector* vecs,
                       const float* b, int ldb, float* c, int ldc) {
  const int tiles = (n + kGradCols - 1) / kGradCols;
  const int narrow = n / tiles, wide_tiles = n % tiles;
  for (int t = 0, j = 0; t < tiles; ++t) {
    const int cols = narrow + (t < wide_tiles ? 1 : 0);
    PatchGradTileOf<kVecs>(cols, depth, patches, vecs, b + j, ldb,
                           c + static_cast<int64_t>(j) * ldc, ldc);
    j += cols;
  }
}

// The lanes of the run vector that starts at patch row r: up to one vector, to the end of its
// kernel row, and to `end`.
inline int RunVectorLanes(int r, int end, const PatchLayout& layout) {
  return Min(Min(kLanes, layout.run - r % layout.run), end - r);
}

// PatchGradRowBlock with `count` (1 .. kGradVecs) vectors, dispatched to its instantiation.
template <int kVecs = 1>
inline void PatchGradRowBlockOf(int count, int n, int depth, const float* const* patches,
                                const RunVector* vecs, const float* b, int ldb, float* c, int ldc) {
  if constexpr (kVecs <= kGradVecs) {
    if (count == kVecs) {
      PatchGradRowBlock<kVecs>(n, depth, patches, vecs, b, ldb, c, ldc);
    } else {
      PatchGradRowBlockOf<kVecs + 1>(count, n, depth, patches, vecs, b, ldb, c, ldc);
    }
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
  // GemmNTAccumulate's passes over the depth, with each tile's rows loaded from the patches in
  // place instead of from a panel copied out of them (that copy was a quarter of this product's
  // time): a tile's vectors each lie inside one kernel row of the padded image, so every load is
  // contiguous there
  const int end = first + m;
  const float* patches[kAccumulateDepth];  // a pass's patches, found once for all its tiles
  for (int p = 0; p < k; p += kAccumulateDepth) {
    const int depth = Min(kAccumulateDepth, k - p);
    const float* bp = b + static_cast<int64_t>(p) * ldb;
    for (int q = 0; q < depth; ++q) patches[q] = input + layout.Start(p + q);
    for (int r = first; r < end;) {
      RunVector vecs[kGradVecs];
      int count = 0;
      for (; count < kGradVecs && r < end; ++count) {
        const int lanes = RunVectorLanes(r, end, layout);
        vecs[count] = {layout.row_stride * (r / layout.run) + r % layout.run, r - first,
                       Isa::FirstLanes(lanes)};
        r += lanes;
      }
      PatchGradRowBlockOf(count, n, depth, patches, vecs, bp, ldb, c, ldc);
    }
  }
}

}  // namespace cher::nn::internal::CHER_NN_KERNEL_SET

#endif  // CHER_NN_AVX2
