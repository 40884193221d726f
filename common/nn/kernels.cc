#include "common/nn/kernels.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>

#include "common/nn/threads.h"
#include "common/util/check.h"
#include "common/util/thread_pool.h"

// the bf16 products where the build holds them (CHER_NN_DISPATCH_BF16) beside the x86 kernels,
// whose dispatch they share
#if CHER_NN_DISPATCH_BF16 && CHER_NN_AVX2
#define CHER_NN_BF16 1
#else
#define CHER_NN_BF16 0
#endif

namespace cher::nn::internal {

#if !CHER_NN_AVX2
namespace portable {
namespace {

// Portable versions: loop orders the compiler vectorises (unit stride innermost), no scratch.
// They are the implementation on builds without AVX2 and FMA (CHER_ARCH=portable).

void ApplyEpilogue(int m, int n, float* c, int ldc, Epilogue epilogue, const float* aux,
                   int ldaux) {
  for (int j = 0; j < n; ++j) {
    float* cj = c + static_cast<long>(j) * ldc;
    switch (epilogue) {
      case Epilogue::kNone:
        break;
      case Epilogue::kBias:
        for (int i = 0; i < m; ++i) cj[i] += aux[i];
        break;
      case Epilogue::kBiasRelu:
        for (int i = 0; i < m; ++i) cj[i] = std::max(cj[i] + aux[i], 0.0f);
        break;
      case Epilogue::kReluMask: {
        const float* mj = aux + static_cast<long>(j) * ldaux;
        for (int i = 0; i < m; ++i) cj[i] = mj[i] > 0.0f ? cj[i] : 0.0f;
        break;
      }
    }
  }
}

}  // namespace

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  for (int j = 0; j < n; ++j) {
    float* cj = c + static_cast<long>(j) * ldc;
    const float* bj = b + static_cast<long>(j) * ldb;
    std::fill(cj, cj + m, 0.0f);
    for (int p = 0; p < k; ++p) {
      const float* ap = a + static_cast<long>(p) * lda;
      const float s = bj[p];
      for (int i = 0; i < m; ++i) cj[i] += ap[i] * s;
    }
  }
  ApplyEpilogue(m, n, c, ldc, epilogue, aux, ldaux);
}

void GemmTN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  for (int j = 0; j < n; ++j) {
    const float* bj = b + static_cast<long>(j) * ldb;
    for (int i = 0; i < m; ++i) {
      const float* ai = a + static_cast<long>(i) * lda;
      float sum = 0.0f;
      for (int p = 0; p < k; ++p) sum += ai[p] * bj[p];
      c[i + static_cast<long>(j) * ldc] = sum;
    }
  }
  ApplyEpilogue(m, n, c, ldc, epilogue, aux, ldaux);
}

void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc) {
  for (int p = 0; p < k; ++p) {
    const float* ap = a + static_cast<long>(p) * lda;
    const float* bp = b + static_cast<long>(p) * ldb;
    for (int j = 0; j < n; ++j) {
      float* cj = c + static_cast<long>(j) * ldc;
      const float s = bp[j];
      for (int i = 0; i < m; ++i) cj[i] += ap[i] * s;
    }
  }
}

void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu,
          float* y) {
  std::copy(bias, bias + m, y);
  for (int p = 0; p < k; ++p) {
    const float* wp = w + static_cast<long>(p) * ldw;
    const float s = x[p];
    for (int i = 0; i < m; ++i) y[i] += wp[i] * s;
  }
  if (relu) {
    for (int i = 0; i < m; ++i) y[i] = std::max(y[i], 0.0f);
  }
}

// no packing: A read in place, as the products above do (named by namespace: the dispatching
// ones of cher::nn::internal are found by argument too)
void GemmNNPanels(bool, int m, int n, int k, const float* a, int lda, float*, const float* b,
                  int ldb, float* c, int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  portable::GemmNN(m, n, k, a, lda, b, ldb, c, ldc, epilogue, aux, ldaux);
}

void GemmTNPanels(bool, int m, int n, int k, const float* a, int lda, float*, const float* b,
                  int ldb, float* c, int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  portable::GemmTN(m, n, k, a, lda, b, ldb, c, ldc, epilogue, aux, ldaux);
}

void GemmPatches(int m, int n, const float* a, int lda, const float* input,
                 const PatchLayout& layout, float* c, int ldc, Epilogue epilogue,
                 const float* aux) {
  // GemmNN's order: each column's sums over the depth, run by run
  for (int j = 0; j < n; ++j) {
    float* cj = c + static_cast<long>(j) * ldc;
    const float* patch = input + layout.Start(j);
    std::fill(cj, cj + m, 0.0f);
    const float* ap = a;
    for (int y = 0; y < layout.runs; ++y) {
      const float* run = patch + layout.row_stride * y;
      for (int r = 0; r < layout.run; ++r, ap += lda) {
        for (int i = 0; i < m; ++i) cj[i] += ap[i] * run[r];
      }
    }
  }
  ApplyEpilogue(m, n, c, ldc, epilogue, aux, 0);
}

void GemmPatchesNTAccumulate(int first, int m, int n, int k, const float* input,
                             const PatchLayout& layout, const float* b, int ldb, float* c,
                             int ldc) {
  // GemmNTAccumulate's order, A's column p read from its patch
  for (int p = 0; p < k; ++p) {
    const float* patch = input + layout.Start(p);
    const float* bp = b + static_cast<long>(p) * ldb;
    for (int j = 0; j < n; ++j) {
      float* cj = c + static_cast<long>(j) * ldc;
      const float s = bp[j];
      for (int i = 0; i < m; ++i) {
        const int r = first + i;
        cj[i] += patch[layout.row_stride * (r / layout.run) + r % layout.run] * s;
      }
    }
  }
}

}  // namespace portable
#endif  // !CHER_NN_AVX2

void AddRowSums(int m, int n, const float* a, int lda, float* sums) {
  for (int j = 0; j < n; ++j) {
    const float* aj = a + static_cast<long>(j) * lda;
    for (int i = 0; i < m; ++i) sums[i] += aj[i];
  }
}

#if !CHER_NN_AVX2
namespace {

const KernelSet& Chosen() {
  static const KernelSet set = {"portable",
                                &portable::GemmNN,
                                &portable::GemmTN,
                                &portable::GemmNTAccumulate,
                                &portable::Gemv,
                                &portable::GemmNNPanels,
                                &portable::GemmTNPanels,
                                &portable::GemmPatches};
  return set;
}
#else

#if CHER_NN_BF16
// kernels_bf16.cc's products
namespace bf16 {
void GemmPanels(bool trans_a, bool pack, int m, int n, int k, const float* a, int lda,
                uint16_t* packed, const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                const float* aux, int ldaux);
void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc);
}  // namespace bf16
#endif

// The sets kernels_x86.cc is compiled into: `base` with the build's flags, and `avx512` for
// x86-64-v4 when the build is x86-64-v3 (CHER_NN_DISPATCH_AVX512).
#define CHER_NN_DECLARE_KERNEL_SET(ns)                                                           \
  namespace ns {                                                                                 \
  void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,   \
              int ldc, Epilogue epilogue, const float* aux, int ldaux);                          \
  void GemmTN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,   \
              int ldc, Epilogue epilogue, const float* aux, int ldaux);                          \
  void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,   \
                        float* c, int ldc);                                                      \
  void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu, \
            float* y);                                                                           \
  void GemmNNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,      \
                    const float* b, int ldb, float* c, int ldc, Epilogue epilogue,               \
                    const float* aux, int ldaux);                                                \
  void GemmTNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,      \
                    const float* b, int ldb, float* c, int ldc, Epilogue epilogue,               \
                    const float* aux, int ldaux);                                                \
  void GemmPatches(int m, int n, const float* a, int lda, const float* input,                    \
                   const PatchLayout& layout, float* c, int ldc, Epilogue epilogue,              \
                   const float* aux);                                                            \
  void GemmPatchesNTAccumulate(int first, int m, int n, int k, const float* input,               \
                               const PatchLayout& layout, const float* b, int ldb, float* c,     \
                               int ldc);                                                         \
  const char* Name();                                                                            \
  }
CHER_NN_DECLARE_KERNEL_SET(base)
#if CHER_NN_DISPATCH_AVX512
CHER_NN_DECLARE_KERNEL_SET(avx512)
#endif
#undef CHER_NN_DECLARE_KERNEL_SET

namespace {

// function-local statics: ready whenever the first product runs, static initialisation included
const KernelSet& Base() {
  static const KernelSet set = {base::Name(),
                                &base::GemmNN,
                                &base::GemmTN,
                                &base::GemmNTAccumulate,
                                &base::Gemv,
                                &base::GemmNNPanels,
                                &base::GemmTNPanels,
                                &base::GemmPatches,
                                &base::GemmPatchesNTAccumulate};
  return set;
}
#if CHER_NN_DISPATCH_AVX512
const KernelSet& Avx512() {
  static const KernelSet set = {avx512::Name(),
                                &avx512::GemmNN,
                                &avx512::GemmTN,
                                &avx512::GemmNTAccumulate,
                                &avx512::Gemv,
                                &avx512::GemmNNPanels,
                                &avx512::GemmTNPanels,
                                &avx512::GemmPatches,
                                &avx512::GemmPatchesNTAccumulate};
  return set;
}
#endif

#if CHER_NN_DISPATCH_AVX512 || CHER_NN_BF16
bool CpuHasAvx512() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
}
#endif

// Whether CHER_NN_KERNELS=avx2 asks for the base set (to compare the sets, or to rule the AVX-512
// copy and the bf16 products out), read once.
bool Avx512RuledOut() {
  static const bool ruled_out = [] {
    const char* asked = std::getenv("CHER_NN_KERNELS");
    const bool base_asked = asked != nullptr && std::strcmp(asked, "avx2") == 0;
    if (asked != nullptr && !base_asked && std::strcmp(asked, "avx512") != 0) {
      std::fprintf(stderr, "cher: CHER_NN_KERNELS='%s' is neither avx2 nor avx512; ignored\n",
                   asked);
    }
    return base_asked;
  }();
  return ruled_out;
}

// Chosen once: the widest set the CPU runs, unless Avx512RuledOut().
const KernelSet& Chosen() {
  static const KernelSet& chosen = []() -> const KernelSet& {
#if CHER_NN_DISPATCH_AVX512
    if (!Avx512RuledOut() && CpuHasAvx512()) return Avx512();
#endif
    return Base();
  }();
  return chosen;
}
#endif  // CHER_NN_AVX2

// The pool the products are split across; none while one thread is asked for.
std::unique_ptr<ThreadPool>& Pool() {
  static std::unique_ptr<ThreadPool> pool;
  return pool;
}

// Whether this thread's calls run without the pool (nn::ScopedOneThread).
thread_local bool one_thread = false;

// The pool this thread's calls split across: none at one thread or inside a ScopedOneThread.
ThreadPool* ActivePool() { return one_thread ? nullptr : Pool().get(); }

// Rows of a part: whole row panels of the widest kernel set (2 × 16 lanes), so no part has a
// ragged panel that the whole product would not have.
constexpr int kPartRows = 32;
// Products smaller than this many multiply-adds run whole: splitting costs a wake-up. A first
// guess (≈ 6 µs of one core's work), not yet measured.
constexpr int64_t kMinSplitMacs = int64_t{1} << 19;

// Runs product(first_row, rows) over rows [0, m) in up to Pool()'s thread count parts of whole
// kPartRows blocks. Each element of C is computed by the same operations in the same order
// whatever the split (the kernels accumulate every element down the depth alone), so results
// are bit-identical to one thread.
template <typename Product>
void SplitRows(int m, int n, int k, Product&& product) {
  ThreadPool* pool = ActivePool();
  const int blocks = (m + kPartRows - 1) / kPartRows;
  if (pool == nullptr || blocks < 2 || int64_t{m} * n * k < kMinSplitMacs) {
    product(0, m);
    return;
  }
  const int per_part = (blocks + pool->threads() - 1) / pool->threads();
  const int parts = (blocks + per_part - 1) / per_part;
  auto part = [&](int t) {
    const int first = t * per_part * kPartRows;
    product(first, std::min(m - first, per_part * kPartRows));
  };
  pool->Run(parts, part);
}

// aux offset to row `first` (the bias per row, the mask per element): both start at row first
inline const float* AuxAt(const float* aux, Epilogue epilogue, int first) {
  return epilogue == Epilogue::kNone ? aux : aux + first;
}

}  // namespace

void RunParts(int parts, void (*part)(void* context, int t), void* context) {
  CHER_DEMAND(parts >= 0 && parts <= Threads());
  ThreadPool* pool = ActivePool();
  if (pool == nullptr) {
    for (int t = 0; t < parts; ++t) part(context, t);
    return;
  }
  pool->Run(parts, part, context);
}

int ElementwiseParts(int64_t n) {
  // below this an elementwise pass (≈ 0.4 ns a float for Adam) costs less than a wake-up
  constexpr int64_t kMinSplitFloats = 16 * 1024;
  const ThreadPool* pool = ActivePool();
  if (pool == nullptr || pool->busy() || n < kMinSplitFloats) return 1;
  return pool->threads();
}

void SetThreads(int threads) {
  CHER_THROW_UNLESS(threads >= 1, "nn threads must be at least 1, got ", threads);
  if (threads == Threads()) return;
  Pool().reset();
  if (threads > 1) Pool() = std::make_unique<ThreadPool>(threads);
}

int Threads() { return Pool() == nullptr ? 1 : Pool()->threads(); }

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  SplitRows(m, n, k, [&](int first, int rows) {
    Chosen().gemm_nn(rows, n, k, a + first, lda, b, ldb, c + first, ldc, epilogue,
                     AuxAt(aux, epilogue, first), ldaux);
  });
}

void GemmNNOnCaller(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
                    int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  Chosen().gemm_nn(m, n, k, a, lda, b, ldb, c, ldc, epilogue, aux, ldaux);
}

void GemmTN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  // C's rows are Aᵀ's rows, i.e. A's columns
  SplitRows(m, n, k, [&](int first, int rows) {
    Chosen().gemm_tn(rows, n, k, a + static_cast<int64_t>(first) * lda, lda, b, ldb, c + first, ldc,
                     epilogue, AuxAt(aux, epilogue, first), ldaux);
  });
}

void GemmNNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                  const float* b, int ldb, float* c, int ldc, Epilogue epilogue, const float* aux,
                  int ldaux) {
  // each part packs, or reads, the panels of its own rows: row `first` starts at first·k
  SplitRows(m, n, k, [&](int first, int rows) {
    Chosen().gemm_nn_panels(pack, rows, n, k, a + first, lda,
                            packed + static_cast<int64_t>(first) * k, b, ldb, c + first, ldc,
                            epilogue, AuxAt(aux, epilogue, first), ldaux);
  });
}

void GemmTNPanels(bool pack, int m, int n, int k, const float* a, int lda, float* packed,
                  const float* b, int ldb, float* c, int ldc, Epilogue epilogue, const float* aux,
                  int ldaux) {
  SplitRows(m, n, k, [&](int first, int rows) {
    Chosen().gemm_tn_panels(pack, rows, n, k, a + static_cast<int64_t>(first) * lda, lda,
                            packed + static_cast<int64_t>(first) * k, b, ldb, c + first, ldc,
                            epilogue, AuxAt(aux, epilogue, first), ldaux);
  });
}

int64_t PackedPanelsSize(int m, int k) {
  return (int64_t{m} + kPartRows - 1) / kPartRows * kPartRows * k;
}

void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc, float* row_sums) {
  SplitRows(m, n, k, [&](int first, int rows) {
    Chosen().gemm_nt_accumulate(rows, n, k, a + first, lda, b, ldb, c + first, ldc);
    // each row's sum runs down the batch in order whatever the split
    if (row_sums != nullptr) AddRowSums(rows, k, a + first, lda, row_sums + first);
  });
}

void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu,
          float* y) {
  Chosen().gemv(m, k, w, ldw, x, bias, relu, y);
}

void GemmPatchesNTAccumulate(int first, int m, int n, int k, const float* input,
                             const PatchLayout& layout, const float* b, int ldb, float* c,
                             int ldc) {
  SplitRows(m, n, k, [&](int part, int rows) {
    Chosen().gemm_patches_nt_accumulate(first + part, rows, n, k, input, layout, b, ldb, c + part,
                                        ldc);
  });
}

void GemmPatches(int m, int n, const float* a, int lda, const float* input,
                 const PatchLayout& layout, float* c, int ldc, Epilogue epilogue,
                 const float* aux) {
  CHER_DEMAND(epilogue == Epilogue::kNone || epilogue == Epilogue::kBias ||
              epilogue == Epilogue::kBiasRelu);
  Chosen().gemm_patches(m, n, a, lda, input, layout, c, ldc, epilogue, aux);
}

const char* Bf16Unavailable() {
#if CHER_NN_BF16
  if (Avx512RuledOut()) return "CHER_NN_KERNELS=avx2 rules the AVX-512 kernels out";
  static const bool cpu_has = [] {
    __builtin_cpu_init();
    return CpuHasAvx512() && __builtin_cpu_supports("avx512bf16");
  }();
  return cpu_has ? nullptr : "this CPU lacks it";
#else
  return "this build holds no bf16 kernels (an x86 build whose compiler takes -mavx512bf16 does)";
#endif
}

bool Bf16Available() { return Bf16Unavailable() == nullptr; }

#if CHER_NN_BF16
namespace {

// A bf16 panel product split by rows of C, each part rounding, or reading, its own rows' panels.
void GemmPanelsBf16(bool trans_a, bool pack, int m, int n, int k, const float* a, int lda,
                    uint16_t* packed, const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                    const float* aux, int ldaux) {
  CHER_DEMAND(Bf16Available() && k >= 1 && k <= kMaxBf16Depth);
  // C's rows are A's rows, or with trans_a A's columns
  const int64_t row_step = trans_a ? lda : 1;
  SplitRows(m, n, k, [&](int first, int rows) {
    bf16::GemmPanels(trans_a, pack, rows, n, k, a + first * row_step, lda,
                     packed + PackedPanelsSizeBf16(first, k), b, ldb, c + first, ldc, epilogue,
                     AuxAt(aux, epilogue, first), ldaux);
  });
}

}  // namespace
#endif

void GemmNNPanelsBf16(bool pack, int m, int n, int k, const float* a, int lda, uint16_t* packed,
                      const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                      const float* aux, int ldaux) {
#if CHER_NN_BF16
  GemmPanelsBf16(false, pack, m, n, k, a, lda, packed, b, ldb, c, ldc, epilogue, aux, ldaux);
#else
  CHER_DEMAND(Bf16Available());
#endif
}

void GemmTNPanelsBf16(bool pack, int m, int n, int k, const float* a, int lda, uint16_t* packed,
                      const float* b, int ldb, float* c, int ldc, Epilogue epilogue,
                      const float* aux, int ldaux) {
#if CHER_NN_BF16
  GemmPanelsBf16(true, pack, m, n, k, a, lda, packed, b, ldb, c, ldc, epilogue, aux, ldaux);
#else
  CHER_DEMAND(Bf16Available());
#endif
}

int64_t PackedPanelsSizeBf16(int m, int k) {
  const int64_t rows = (int64_t{m} + kPartRows - 1) / kPartRows * kPartRows;
  return rows * ((int64_t{k} + 1) / 2 * 2);
}

void GemmNTAccumulateBf16(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                          float* c, int ldc, float* row_sums, const float* sums_of, int sums_k) {
#if CHER_NN_BF16
  CHER_DEMAND(Bf16Available());
  SplitRows(m, n, k, [&](int first, int rows) {
    bf16::GemmNTAccumulate(rows, n, k, a + first, lda, b, ldb, c + first, ldc);
    if (row_sums != nullptr) AddRowSums(rows, sums_k, sums_of + first, lda, row_sums + first);
  });
#else
  CHER_DEMAND(Bf16Available());
#endif
}

const char* KernelVariant() { return Chosen().name; }

std::vector<const KernelSet*> AvailableKernelSets() {
  std::vector<const KernelSet*> sets = {&Chosen()};
#if CHER_NN_DISPATCH_AVX512
  for (const KernelSet* set : {&Avx512(), &Base()}) {
    if (set != sets.front() && (set == &Base() || CpuHasAvx512())) sets.push_back(set);
  }
#endif
  return sets;
}

}  // namespace cher::nn::internal

namespace cher::nn {

ScopedOneThread::ScopedOneThread() : was_(internal::one_thread) { internal::one_thread = true; }
ScopedOneThread::~ScopedOneThread() { internal::one_thread = was_; }

void SetThreads(int threads) { internal::SetThreads(threads); }
int Threads() { return internal::Threads(); }

void RunSideBySide(int tasks, void (*task)(void* context, int t), void* context) {
  CHER_DEMAND(tasks >= 0 && tasks <= kMaxSideBySideTasks);
  ThreadPool* pool = internal::ActivePool();
  if (pool == nullptr || tasks < 2 || tasks > pool->threads()) {
    for (int t = 0; t < tasks; ++t) task(context, t);
    return;
  }
  // a pool thread must not throw out of its loop: each task's exception waits here
  std::array<std::exception_ptr, kMaxSideBySideTasks> errors;
  auto guarded = [&](int t) {
    try {
      task(context, t);
    } catch (...) {
      errors[static_cast<size_t>(t)] = std::current_exception();
    }
  };
  pool->Run(tasks, guarded);
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
}

}  // namespace cher::nn
