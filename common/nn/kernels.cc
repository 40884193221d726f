#include "common/nn/kernels.h"

#include <algorithm>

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
#endif

}  // namespace cher::nn::internal
