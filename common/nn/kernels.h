#pragma once
/// @file
/// The dense kernels under Mlp: column-major float products with fused epilogues. Internal to
/// cher::nn; callers use Mlp. Every kernel works on raw pointers with leading dimensions and
/// allocates nothing; the x86 products keep one packed panel of A on the stack (up to 128 KiB).

// The x86 SIMD kernels (kernels_x86.cc: AVX2 + FMA, or AVX-512 where targeted) replace the
// portable ones (kernels.cc) when the instruction set allows; the default build (x86-64-v3) and
// -march=native do. The default build also holds an AVX-512 copy of them and uses it on CPUs that
// have AVX-512 (F, BW, DQ, VL), unless the environment says CHER_NN_KERNELS=avx2. x86 builds
// also hold bfloat16 products (kernels_bf16.cc) for CPUs with AVX512_BF16, which Mlp uses at
// Precision::kBf16.
#if defined(__AVX2__) && defined(__FMA__)
#define CHER_NN_AVX2 1
#else
#define CHER_NN_AVX2 0
#endif

#include <algorithm>
#include <cstdint>
#include <vector>

namespace cher::nn::internal {

/// What a product does to its result before storing it.
enum class Epilogue {
  kNone,      ///< C = A·B
  kBias,      ///< C = A·B + bias (one value per row)
  kBiasRelu,  ///< C = max(A·B + bias, 0)
  kReluMask,  ///< C = A·B where mask > 0, else 0 (the ReLU derivative, mask = its output)
};

/// C (m×n, ldc) = epilogue(A (m×k, lda) · B (k×n, ldb)). `aux` is the bias (m values) for kBias
/// and kBiasRelu, or the mask (m×n, ldaux) for kReluMask; unused for kNone.
void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux);

/// GemmNN on the calling thread alone, never split: for single-sample inference, which may run on
/// several threads at once while the pool serves another.
void GemmNNOnCaller(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
                    int ldc, Epilogue epilogue, const float* aux, int ldaux);

/// C (m×n, ldc) = epilogue(Aᵀ · B), where A is k×m (lda) and B k×n (ldb): the input-gradient
/// product Wᵀ·δ read straight from the weights.
void GemmTN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux);

/// GemmNN and GemmTN that keep A's packed row panels for the next product with the same A, m and
/// k (the pieces of one batch): with `pack` they pack A (or Aᵀ) into `packed` as they go, without
/// it they read the panels an earlier call left there. `packed` holds PackedPanelsSize(m, k)
/// floats. Each element of C is the same bits as GemmNN's or GemmTN's (GemmTN's for k up to the
/// kernels' packing depth, 1024; deeper, the panels' product is used). The portable kernels read
/// A in place and leave `packed` alone.
void GemmNNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                  const float* b, int ldb, float* c, int ldc, Epilogue epilogue, const float* aux,
                  int ldaux);
void GemmTNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                  const float* b, int ldb, float* c, int ldc, Epilogue epilogue, const float* aux,
                  int ldaux);
/// Floats of the packed panels of an m × k A (rows rounded up to the widest panel, 32).
int64_t PackedPanelsSize(int m, int k);

/// C (m×n, ldc) += A (m×k, lda) · Bᵀ, where B is n×k (ldb): the weight-gradient product
/// dW += δ·aᵀ with the batch as k. With `row_sums` (m values), also row_sums += A's row sums
/// (the bias gradient), each thread for the rows of C it computes, so no thread reads the rows
/// of δ another wrote.
void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc, float* row_sums = nullptr);

/// Whether the bf16 products below run here: this build holds them (kernels_bf16.cc, x86 builds
/// whose compiler takes -mavx512bf16), the CPU has AVX512_BF16 beside AVX-512 F, BW, DQ and VL,
/// and CHER_NN_KERNELS=avx2 does not rule the AVX-512 kernels out.
bool Bf16Available();
/// Why they do not, for an error message (nullptr where they do).
const char* Bf16Unavailable();

/// Deepest product the bf16 forward and input-gradient kernels take (their B is rounded into a
/// stack buffer a column at least at a time).
inline constexpr int kMaxBf16Depth = 32768;

/// GemmNNPanels and GemmTNPanels with A and B rounded to bfloat16 (to nearest even) and their
/// products summed in float, as vdpbf16ps does: two depths at a time, an odd k ending with a
/// zero pair. `packed` holds PackedPanelsSizeBf16(m, k) values: A's panels, rounded into it when
/// `pack`, else read as an earlier call with the same A, m and k left them. B is rounded on each
/// call. Each element of C is the same bits however the rows are split. k ≤ kMaxBf16Depth;
/// only where Bf16Available().
void GemmNNPanelsBf16(bool pack, int m, int n, int k, const float* a, int lda, uint16_t* packed,
                      const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                      const float* aux, int ldaux);
void GemmTNPanelsBf16(bool pack, int m, int n, int k, const float* a, int lda, uint16_t* packed,
                      const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                      const float* aux, int ldaux);
/// bf16 values of the packed panels of an m × k A for the bf16 products (rows rounded up to 32,
/// k to even).
int64_t PackedPanelsSizeBf16(int m, int k);

/// GemmNTAccumulate with A and B rounded to bfloat16 and the products summed in float, two
/// depths at a time (an odd k ending with a zero pair); k may be 0. With `row_sums`, also
/// row_sums += the float row sums of `sums_of` (m × sums_k, lda): the bias gradient, from the
/// unrounded δ, whose columns may differ from the product's (Mlp's pieces pair columns across
/// them). Only where Bf16Available().
void GemmNTAccumulateBf16(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                          float* c, int ldc, float* row_sums = nullptr,
                          const float* sums_of = nullptr, int sums_k = 0);

/// Where a convolution's patches lie in its zero-padded input (conv.cc): the patch of output
/// position q (q = ox + out_w·(oy + out_h·i) for image i) is `runs` runs of `run` floats starting
/// at input + Start(q), run y at row_stride·y beyond the first. im2col would copy exactly these.
struct PatchLayout {
  int out_h = 0, out_w = 0;
  int64_t image_stride = 0;  ///< floats from one padded image to the next
  int64_t y_stride = 0;      ///< floats from one output row's patches to the next's (stride·row)
  int64_t x_stride = 0;      ///< floats from one output column's patch to the next's
  int runs = 0, run = 0;     ///< kernel rows, and floats of one (kernel · channels)
  int64_t row_stride = 0;    ///< floats from one kernel row to the next (a padded image row)

  int depth() const { return runs * run; }
  int64_t Start(int64_t q) const {
    const int64_t per_image = int64_t{out_h} * out_w;
    const int64_t i = q / per_image, at = q % per_image;
    return image_stride * i + y_stride * (at / out_w) + x_stride * (at % out_w);
  }
};

/// C (m×n, ldc) = epilogue(A (m × layout.depth(), lda) · B) for kNone, kBias or kBiasRelu, where
/// B's column q is the patch of output position q read from `input` in place: GemmNN over the
/// im2col matrix of those patches, each element of C the same bits, without the matrix. On the
/// calling thread.
void GemmPatches(int m, int n, const float* a, int lda, const float* input,
                 const PatchLayout& layout, float* c, int ldc, Epilogue epilogue, const float* aux);

/// C (m×n, ldc) += A · Bᵀ, where A is rows [first, first + m) of the patch matrix (depth ×
/// k: column q the patch of output position q, read from `input` in place) and B is n×k (ldb):
/// a convolution's weight gradient dWᵀ += patches·δᵀ, GemmNTAccumulate over the im2col matrix,
/// each element the same bits, without the matrix. Split by rows as GemmNTAccumulate is.
void GemmPatchesNTAccumulate(int first, int m, int n, int k, const float* input,
                             const PatchLayout& layout, const float* b, int ldb, float* c, int ldc);

/// y (m) = W (m×k, ldw) · x (k) + bias, then max(·, 0) when `relu`: single-sample inference.
void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu,
          float* y);

/// sums (m) += row sums of A (m×n, lda): the bias gradient.
void AddRowSums(int m, int n, const float* a, int lda, float* sums);

/// See cher::nn::SetThreads (common/nn/threads.h): GemmNN, GemmTN and GemmNTAccumulate split.
void SetThreads(int threads);
int Threads();

/// Runs part(context, t) for every t in [0, parts) (parts ≤ Threads()) on the products' pool;
/// one after another on the caller without a pool, or while the pool runs other work.
void RunParts(int parts, void (*part)(void* context, int t), void* context);

/// The pieces an elementwise pass over n floats should be split into now: Threads() when the
/// pool runs nothing else and n is worth it, else 1.
int ElementwiseParts(int64_t n);

/// Runs span(begin, end) over [0, n) in ElementwiseParts(n) contiguous pieces of whole 64-byte
/// lines (for arrays that start on one), so no line is written by two threads. For elementwise
/// passes (Adam, Polyak), whose results do not depend on the split.
template <typename Span>
void SplitElementwise(int64_t n, Span& span) {
  const int parts = ElementwiseParts(n);
  if (parts == 1) {
    span(int64_t{0}, n);
    return;
  }
  constexpr int64_t kLine = 16;  // floats in a cache line
  const int64_t per = ((n + parts - 1) / parts + kLine - 1) / kLine * kLine;
  auto part = [&](int t) {
    const int64_t begin = t * per;
    if (begin < n) span(begin, std::min(n, begin + per));
  };
  RunParts(
      parts, [](void* c, int t) { (*static_cast<decltype(part)*>(c))(t); }, &part);
}

/// The name of the kernel set in use ("avx2-fma", "avx512", "portable"), for reports.
const char* KernelVariant();

/// One compiled set of the products above.
struct KernelSet {
  const char* name;  ///< as KernelVariant() names it
  decltype(&GemmNN) gemm_nn;
  decltype(&GemmTN) gemm_tn;
  void (*gemm_nt_accumulate)(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                             float* c, int ldc);
  decltype(&Gemv) gemv;
  decltype(&GemmNNPanels) gemm_nn_panels;
  decltype(&GemmTNPanels) gemm_tn_panels;
  decltype(&GemmPatches) gemm_patches;
  decltype(&GemmPatchesNTAccumulate) gemm_patches_nt_accumulate;
};

/// Every kernel set in this build that this CPU can run, the one in use first (tests check each).
std::vector<const KernelSet*> AvailableKernelSets();

}  // namespace cher::nn::internal
