#include "common/nn/kernels.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace cher::nn::internal {

#if !CHER_NN_AVX2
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

#endif  // CHER_NN_AVX2

void AddRowSums(int m, int n, const float* a, int lda, float* sums) {
  for (int j = 0; j < n; ++j) {
    const float* aj = a + static_cast<long>(j) * lda;
    for (int i = 0; i < m; ++i) sums[i] += aj[i];
  }
}

#if !CHER_NN_AVX2
const char* KernelVariant() { return "portable"; }

std::vector<const KernelSet*> AvailableKernelSets() {
  static const KernelSet kPortable = {"portable", &GemmNN, &GemmTN, &GemmNTAccumulate, &Gemv};
  return {&kPortable};
}
#else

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
  static const KernelSet set = {base::Name(), &base::GemmNN, &base::GemmTN, &base::GemmNTAccumulate,
                                &base::Gemv};
  return set;
}
#if CHER_NN_DISPATCH_AVX512
const KernelSet& Avx512() {
  static const KernelSet set = {avx512::Name(), &avx512::GemmNN, &avx512::GemmTN,
                                &avx512::GemmNTAccumulate, &avx512::Gemv};
  return set;
}

bool CpuHasAvx512() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
}
#endif

// Chosen once: the widest set the CPU runs, unless CHER_NN_KERNELS=avx2 asks for the base one
// (to compare them, or to rule the AVX-512 copy out).
const KernelSet& Chosen() {
  static const KernelSet& chosen = []() -> const KernelSet& {
    const char* asked = std::getenv("CHER_NN_KERNELS");
    const bool base_asked = asked != nullptr && std::strcmp(asked, "avx2") == 0;
    if (asked != nullptr && !base_asked && std::strcmp(asked, "avx512") != 0) {
      std::fprintf(stderr, "cher: CHER_NN_KERNELS='%s' is neither avx2 nor avx512; ignored\n",
                   asked);
    }
#if CHER_NN_DISPATCH_AVX512
    if (!base_asked && CpuHasAvx512()) return Avx512();
#endif
    return Base();
  }();
  return chosen;
}

}  // namespace

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  Chosen().gemm_nn(m, n, k, a, lda, b, ldb, c, ldc, epilogue, aux, ldaux);
}

void GemmTN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c,
            int ldc, Epilogue epilogue, const float* aux, int ldaux) {
  Chosen().gemm_tn(m, n, k, a, lda, b, ldb, c, ldc, epilogue, aux, ldaux);
}

void GemmNTAccumulate(int m, int n, int k, const float* a, int lda, const float* b, int ldb,
                      float* c, int ldc) {
  Chosen().gemm_nt_accumulate(m, n, k, a, lda, b, ldb, c, ldc);
}

void Gemv(int m, int k, const float* w, int ldw, const float* x, const float* bias, bool relu,
          float* y) {
  Chosen().gemv(m, k, w, ldw, x, bias, relu, y);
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
#endif  // CHER_NN_AVX2

}  // namespace cher::nn::internal
