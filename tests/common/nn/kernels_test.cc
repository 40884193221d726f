// Tests common/nn/kernels.cc and kernels_x86.cc: every kernel set this build holds and this CPU
// runs (the default build on an AVX-512 CPU: the AVX-512 copy and the AVX2 one) against double
// reference sums.
#include "common/nn/kernels.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/rng.h"

namespace cher::nn::internal {
namespace {

std::vector<float> Random(size_t n, Rng& rng) {
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.Uniform(-1, 1));
  return v;
}

// Each test runs once per kernel set, calling it directly (not through the dispatch).
class KernelsTest : public ::testing::TestWithParam<const KernelSet*> {
 protected:
  const KernelSet& set() const { return *GetParam(); }
};

INSTANTIATE_TEST_SUITE_P(EveryKernelSet, KernelsTest, ::testing::ValuesIn(AvailableKernelSets()),
                         [](const ::testing::TestParamInfo<const KernelSet*>& info) {
                           std::string name = info.param->name;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

TEST(KernelDispatchTest, TheSetInUseIsTheFirstAvailableAndTheBaseOneIsAlwaysThere) {
  const std::vector<const KernelSet*> sets = AvailableKernelSets();
  ASSERT_FALSE(sets.empty());
  EXPECT_STREQ(sets.front()->name, KernelVariant());
#if CHER_NN_AVX2
  bool has_avx2 = false;
  for (const KernelSet* s : sets) has_avx2 |= std::string(s->name) == "avx2-fma";
  // the native build of an AVX-512 host compiles only its widest set
  EXPECT_TRUE(has_avx2 || std::string(KernelVariant()) == "avx512");
#endif
}

// Shapes around every block edge of the kernels (row blocks of 8/16/32, column blocks of 4–12).
const int kSizes[] = {1, 2, 3, 5, 7, 8, 9, 15, 16, 17, 24, 31, 33, 38, 47, 64, 65};

TEST_P(KernelsTest, GemmNNMatchesReferenceForEveryEpilogue) {
  Rng rng(1);
  for (int m : kSizes) {
    for (int n : {1, 2, 5, 6, 7, 12, 13, 25}) {
      for (int k : {1, 3, 8, 38}) {
        // leading dimensions larger than the rows, as for views into bigger matrices
        const int lda = m + 3, ldb = k + 1, ldc = m + 2, ldaux = m + 1;
        const std::vector<float> a = Random(static_cast<size_t>(lda) * k, rng);
        const std::vector<float> b = Random(static_cast<size_t>(ldb) * n, rng);
        const std::vector<float> bias = Random(m, rng);
        const std::vector<float> mask = Random(static_cast<size_t>(ldaux) * n, rng);
        for (Epilogue ep :
             {Epilogue::kNone, Epilogue::kBias, Epilogue::kBiasRelu, Epilogue::kReluMask}) {
          const float sentinel = 12345.0f;
          std::vector<float> dut(static_cast<size_t>(ldc) * n, sentinel);
          const float* aux = ep == Epilogue::kReluMask ? mask.data() : bias.data();
          set().gemm_nn(m, n, k, a.data(), lda, b.data(), ldb, dut.data(), ldc, ep, aux, ldaux);
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < m; ++i) {
              double sum = 0;
              for (int p = 0; p < k; ++p) sum += double{a[i + p * lda]} * b[p + j * ldb];
              if (ep == Epilogue::kBias || ep == Epilogue::kBiasRelu) sum += bias[i];
              if (ep == Epilogue::kBiasRelu) sum = std::max(sum, 0.0);
              if (ep == Epilogue::kReluMask && !(mask[i + j * ldaux] > 0)) sum = 0;
              ASSERT_NEAR(dut[i + j * ldc], sum, 1e-5 * (1 + k))
                  << "m " << m << " n " << n << " k " << k << " epilogue " << static_cast<int>(ep);
            }
            // rows past m in each column are left alone
            for (int i = m; i < ldc; ++i) ASSERT_EQ(dut[i + j * ldc], sentinel);
          }
        }
      }
    }
  }
}

TEST_P(KernelsTest, GemmNTAccumulateMatchesReference) {
  Rng rng(2);
  for (int m : kSizes) {
    for (int n : {1, 3, 6, 7, 12, 13, 38}) {
      for (int k : {1, 4, 9, 128}) {
        const int lda = m + 1, ldb = n + 2, ldc = m + 3;
        const std::vector<float> a = Random(static_cast<size_t>(lda) * k, rng);
        const std::vector<float> b = Random(static_cast<size_t>(ldb) * k, rng);
        const std::vector<float> c0 = Random(static_cast<size_t>(ldc) * n, rng);
        std::vector<float> dut = c0;
        set().gemm_nt_accumulate(m, n, k, a.data(), lda, b.data(), ldb, dut.data(), ldc);
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < ldc; ++i) {
            double sum = c0[i + j * ldc];
            if (i < m) {
              for (int p = 0; p < k; ++p) sum += double{a[i + p * lda]} * b[j + p * ldb];
            }
            ASSERT_NEAR(dut[i + j * ldc], sum, 1e-5 * (1 + k))
                << "m " << m << " n " << n << " k " << k;
          }
        }
      }
    }
  }
}

TEST_P(KernelsTest, DeepProductsBeyondThePackedDepthMatchReference) {
  // depths past the kernels' packing limit take the unpacked path
  Rng rng(5);
  for (int m : {9, 16, 33}) {
    for (int k : {1023, 1024, 1025, 2100}) {
      const int n = 7;
      const std::vector<float> a = Random(static_cast<size_t>(m) * k, rng);
      const std::vector<float> b = Random(static_cast<size_t>(k) * n, rng);
      const std::vector<float> bias = Random(m, rng);
      std::vector<float> nn(static_cast<size_t>(m) * n), nt(static_cast<size_t>(m) * n, 0.5f);
      set().gemm_nn(m, n, k, a.data(), m, b.data(), k, nn.data(), m, Epilogue::kBias, bias.data(),
                    0);
      // the NT product takes B as n × k
      std::vector<float> bt(static_cast<size_t>(n) * k);
      for (int p = 0; p < k; ++p) {
        for (int j = 0; j < n; ++j) bt[j + p * n] = b[p + j * k];
      }
      set().gemm_nt_accumulate(m, n, k, a.data(), m, bt.data(), n, nt.data(), m);
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < m; ++i) {
          double sum = 0;
          for (int p = 0; p < k; ++p) sum += double{a[i + p * m]} * b[p + j * k];
          ASSERT_NEAR(nn[i + j * m], sum + bias[i], 1e-5 * k) << "m " << m << " k " << k;
          ASSERT_NEAR(nt[i + j * m], sum + 0.5, 1e-5 * k) << "m " << m << " k " << k;
        }
      }
    }
  }
}

TEST_P(KernelsTest, TheWeightGradientAddsItsTermsInOrderWhateverTheDepth) {
  // A convolution's weight gradient sums over thousands of positions, which the SIMD kernels
  // take in passes: each element must still be C, then one fused multiply-add per p in order —
  // the bits of the plain loop, so a longer batch never changes how a sum is rounded.
  if (std::string(set().name) == "portable") GTEST_SKIP() << "the portable set may not fuse";
  Rng rng(6);
  for (int m : {16, 75}) {
    for (int k : {255, 256, 257, 1000, 3000}) {
      const int n = 16;
      const std::vector<float> a = Random(static_cast<size_t>(m) * k, rng);
      const std::vector<float> b = Random(static_cast<size_t>(n) * k, rng);
      const std::vector<float> c0 = Random(static_cast<size_t>(m) * n, rng);
      std::vector<float> dut = c0;
      set().gemm_nt_accumulate(m, n, k, a.data(), m, b.data(), n, dut.data(), m);
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < m; ++i) {
          float sum = c0[i + j * m];
          for (int p = 0; p < k; ++p) sum = std::fma(a[i + p * m], b[j + p * n], sum);
          ASSERT_EQ(dut[i + j * m], sum) << "m " << m << " k " << k << " at " << i << ", " << j;
        }
      }
    }
  }
}

TEST_P(KernelsTest, GemvMatchesReference) {
  Rng rng(3);
  for (int m : {1, 5, 8, 9, 31, 64, 65, 100, 256, 257}) {
    for (int k : {1, 7, 30, 256}) {
      for (bool relu : {false, true}) {
        const int ldw = m + 1;
        const std::vector<float> w = Random(static_cast<size_t>(ldw) * k, rng);
        const std::vector<float> x = Random(k, rng), bias = Random(m, rng);
        std::vector<float> dut(m + 1, 777.0f);
        set().gemv(m, k, w.data(), ldw, x.data(), bias.data(), relu, dut.data());
        for (int i = 0; i < m; ++i) {
          double sum = bias[i];
          for (int p = 0; p < k; ++p) sum += double{w[i + p * ldw]} * x[p];
          if (relu) sum = std::max(sum, 0.0);
          ASSERT_NEAR(dut[i], sum, 1e-5 * (1 + k)) << "m " << m << " k " << k;
        }
        EXPECT_EQ(dut[m], 777.0f);
      }
    }
  }
}

TEST(RowSumsTest, RowSumsAccumulate) {
  Rng rng(4);
  for (int m : {1, 3, 8, 17, 38, 256}) {
    for (int n : {1, 2, 9, 64, 256}) {
      const std::vector<float> a = Random(static_cast<size_t>(m + 1) * n, rng);
      std::vector<float> sums(m, 1.0f);
      AddRowSums(m, n, a.data(), m + 1, sums.data());
      for (int i = 0; i < m; ++i) {
        double sum = 1.0;
        for (int j = 0; j < n; ++j) sum += a[i + j * (m + 1)];
        ASSERT_NEAR(sums[i], sum, 1e-5 * (1 + n));
      }
    }
  }
}

TEST_P(KernelsTest, GemmTNMatchesReferenceForEveryEpilogue) {
  Rng rng(6);
  // depths past 1024 take the unpacked dot-product path
  for (int m : kSizes) {
    for (int n : {1, 5, 6, 7, 12, 13}) {
      for (int k : {1, 7, 8, 9, 38, 256, 1100}) {
        if (k == 1100 && m > 17) continue;  // keeps the test fast
        const int lda = k + 3, ldb = k + 1, ldc = m + 2, ldaux = m + 1;
        const std::vector<float> a = Random(static_cast<size_t>(lda) * m, rng);
        const std::vector<float> b = Random(static_cast<size_t>(ldb) * n, rng);
        const std::vector<float> bias = Random(m, rng);
        const std::vector<float> mask = Random(static_cast<size_t>(ldaux) * n, rng);
        for (Epilogue ep :
             {Epilogue::kNone, Epilogue::kBias, Epilogue::kBiasRelu, Epilogue::kReluMask}) {
          const float sentinel = -999.0f;
          std::vector<float> dut(static_cast<size_t>(ldc) * n, sentinel);
          const float* aux = ep == Epilogue::kReluMask ? mask.data() : bias.data();
          set().gemm_tn(m, n, k, a.data(), lda, b.data(), ldb, dut.data(), ldc, ep, aux, ldaux);
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < m; ++i) {
              double sum = 0;
              for (int p = 0; p < k; ++p) sum += double{a[p + i * lda]} * b[p + j * ldb];
              if (ep == Epilogue::kBias || ep == Epilogue::kBiasRelu) sum += bias[i];
              if (ep == Epilogue::kBiasRelu) sum = std::max(sum, 0.0);
              if (ep == Epilogue::kReluMask && !(mask[i + j * ldaux] > 0)) sum = 0;
              ASSERT_NEAR(dut[i + j * ldc], sum, 1e-5 * (1 + k))
                  << "m " << m << " n " << n << " k " << k << " epilogue " << static_cast<int>(ep);
            }
            for (int i = m; i < ldc; ++i) ASSERT_EQ(dut[i + j * ldc], sentinel);
          }
        }
      }
    }
  }
}

TEST_P(KernelsTest, KeptPanelsGiveTheUnpackedProductsBits) {
  // GemmNNPanels and GemmTNPanels packing A into the caller's buffer, then reading it back for
  // another B, give every element the bits GemmNN and GemmTN give it (GemmTN up to the packing
  // depth), and write nothing past PackedPanelsSize
  Rng rng(8);
  for (int m : kSizes) {
    for (int n : {1, 6, 13}) {
      for (int k : {1, 8, 38, 256, 1100}) {
        if (k == 1100 && m > 17) continue;  // keeps the test fast
        for (const bool transposed : {false, true}) {
          const int lda = (transposed ? k : m) + 3, ldb = k + 1, ldc = m + 2;
          const std::vector<float> a = Random(static_cast<size_t>(lda) * (transposed ? m : k), rng);
          const std::vector<float> bias = Random(m, rng);
          const float guard = 777.0f;
          std::vector<float> panels(static_cast<size_t>(PackedPanelsSize(m, k)) + 64, guard);
          for (const bool pack : {true, false}) {
            const std::vector<float> b = Random(static_cast<size_t>(ldb) * n, rng);
            std::vector<float> want(static_cast<size_t>(ldc) * n, 0.f), got = want;
            if (transposed) {
              set().gemm_tn(m, n, k, a.data(), lda, b.data(), ldb, want.data(), ldc,
                            Epilogue::kBiasRelu, bias.data(), 0);
              set().gemm_tn_panels(pack, m, n, k, a.data(), lda, panels.data(), b.data(), ldb,
                                   got.data(), ldc, Epilogue::kBiasRelu, bias.data(), 0);
            } else {
              set().gemm_nn(m, n, k, a.data(), lda, b.data(), ldb, want.data(), ldc,
                            Epilogue::kBiasRelu, bias.data(), 0);
              set().gemm_nn_panels(pack, m, n, k, a.data(), lda, panels.data(), b.data(), ldb,
                                   got.data(), ldc, Epilogue::kBiasRelu, bias.data(), 0);
            }
            const std::string where = "m " + std::to_string(m) + " n " + std::to_string(n) + " k " +
                                      std::to_string(k) + (transposed ? " TN" : " NN") +
                                      (pack ? " packing" : " packed");
            if (!transposed || k <= 1024) {
              ASSERT_EQ(got, want) << where;
            } else {
              for (size_t e = 0; e < got.size(); ++e) ASSERT_NEAR(got[e], want[e], 1e-3) << where;
            }
            for (size_t e = panels.size() - 64; e < panels.size(); ++e) {
              ASSERT_EQ(panels[e], guard) << where;
            }
          }
        }
      }
    }
  }
}

TEST_P(KernelsTest, PatchProductsAreTheProductsOverTheIm2colMatrixBitForBit) {
  Rng rng(6);
  // (kernel, stride, channels, output rows, output columns, images): the visual task's three
  // layers among them (5, 2, 3 | 16 | 16 x 16), odd sizes around the tiles' edges
  struct Geometry {
    int kernel, stride, channels, out_h, out_w, images;
  };
  const Geometry geometries[] = {{5, 2, 3, 16, 16, 2}, {5, 2, 16, 8, 8, 3}, {5, 2, 16, 4, 4, 5},
                                 {3, 1, 2, 5, 7, 2},   {1, 1, 4, 3, 3, 1},  {4, 3, 1, 2, 13, 2}};
  for (const Geometry& g : geometries) {
    PatchLayout layout;
    layout.out_h = g.out_h;
    layout.out_w = g.out_w;
    const int padded_h = (g.out_h - 1) * g.stride + g.kernel + 1;  // one row to spare
    const int padded_w = (g.out_w - 1) * g.stride + g.kernel + 2;
    layout.row_stride = int64_t{padded_w} * g.channels;
    layout.image_stride = layout.row_stride * padded_h;
    layout.y_stride = layout.row_stride * g.stride;
    layout.x_stride = int64_t{g.stride} * g.channels;
    layout.runs = g.kernel;
    layout.run = g.kernel * g.channels;
    const std::vector<float> input =
        Random(static_cast<size_t>(layout.image_stride) * g.images, rng);
    const int n = g.out_h * g.out_w * g.images, k = layout.depth();
    // the im2col matrix of the same patches, copied by the layout's own definition
    std::vector<float> cols(static_cast<size_t>(k) * n);
    for (int q = 0; q < n; ++q) {
      for (int y = 0; y < layout.runs; ++y) {
        for (int r = 0; r < layout.run; ++r) {
          cols[static_cast<size_t>(q) * k + y * layout.run + r] =
              input[layout.Start(q) + layout.row_stride * y + r];
        }
      }
    }
    for (int m : {1, 7, 16, 17, 32, 33}) {
      const int lda = m + 1, ldc = m + 2;
      const std::vector<float> a = Random(static_cast<size_t>(lda) * k, rng);
      const std::vector<float> bias = Random(m, rng);
      for (Epilogue ep : {Epilogue::kNone, Epilogue::kBias, Epilogue::kBiasRelu}) {
        std::vector<float> want(static_cast<size_t>(ldc) * n, 7.0f), dut = want;
        set().gemm_nn(m, n, k, a.data(), lda, cols.data(), k, want.data(), ldc, ep, bias.data(), 0);
        set().gemm_patches(m, n, a.data(), lda, input.data(), layout, dut.data(), ldc, ep,
                           bias.data());
        // the same bits, rows past m left alone
        ASSERT_EQ(dut, want) << "kernel " << g.kernel << " channels " << g.channels << " m " << m
                             << " epilogue " << static_cast<int>(ep);
      }
    }
    // the weight gradient's product: rows [first, first + rows) of the patches times δᵀ
    for (int filters : {1, 7, 16, 17}) {
      const int ldb = filters + 1, ldc = k + 3;
      const std::vector<float> delta = Random(static_cast<size_t>(ldb) * n, rng);
      const std::vector<float> c0 = Random(static_cast<size_t>(ldc) * filters, rng);
      for (const auto& [first, rows] : {std::pair{0, k}, std::pair{k / 3, k - k / 3},
                                        std::pair{k / 2, std::min(k - k / 2, 33)}}) {
        std::vector<float> want = c0, dut = c0;
        set().gemm_nt_accumulate(rows, filters, n, cols.data() + first, k, delta.data(), ldb,
                                 want.data(), ldc);
        set().gemm_patches_nt_accumulate(first, rows, filters, n, input.data(), layout,
                                         delta.data(), ldb, dut.data(), ldc);
        ASSERT_EQ(dut, want) << "kernel " << g.kernel << " channels " << g.channels << " filters "
                             << filters << " rows " << first << "+" << rows;
      }
    }
  }
}

}  // namespace
}  // namespace cher::nn::internal
