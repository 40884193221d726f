// Tests common/nn/kernels_bf16.cc through kernels.cc's bf16 entry points: each product against
// double sums of its operands rounded to bf16 (only the float summation differs, so the bound is
// float's) and of the unrounded operands (the bound of the rounding itself).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/kernels.h"
#include "common/nn/threads.h"
#include "common/util/rng.h"

namespace cher::nn::internal {
namespace {

// float's unit roundoff and bf16's (8 significant bits, to nearest: |x̃ − x| ≤ 2^-8·|x|)
constexpr double kFloatU = 0x1p-24;
constexpr double kBf16U = 0x1p-8;

// What vcvtne2ps2bf16 makes of x, as a float: to nearest even on the upper 16 bits, denormals
// to zero (the instruction treats them so). Finite x only.
float RoundBf16(float x) {
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  if ((bits & 0x7f800000u) == 0) bits &= 0x80000000u;
  bits = (bits + 0x7fffu + ((bits >> 16) & 1u)) & 0xffff0000u;
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

// Sums of one element of C: of the rounded operands' products, of the unrounded ones', and of
// the absolute values of each, beside the value the sum starts from (bias or C's old value).
struct Sums {
  double rounded = 0, exact = 0, rounded_abs = 0, exact_abs = 0;
  double init = 0;
  void Add(float a, float b) {
    const double r = double{RoundBf16(a)} * RoundBf16(b), e = double{a} * b;
    rounded += r;
    exact += e;
    rounded_abs += std::abs(r);
    exact_abs += std::abs(e);
  }
};

// Checks one element against both references. A sum of k float additions (k products in pairs,
// an odd k's zero pair one more) errs by at most (k + 1)·u·(|init| + Σ|terms|) (recursive
// summation, u = 2^-24), which (k + 2)·u covers with the second-order terms. Against the
// unrounded operands each product also errs by |ãb̃ − ab| ≤ ((1 + 2^-8)² − 1)·|ab|, summed over
// the terms, and Σ|ãb̃| ≤ (1 + 2^-8)²·Σ|ab|. ReLU (1-Lipschitz) and the mask keep both bounds.
void ExpectNear(float got, const Sums& s, int k, bool relu, const std::string& where) {
  const double summing = (k + 2) * kFloatU;
  const double product = (1 + kBf16U) * (1 + kBf16U) - 1;
  const auto finish = [&](double sum) { return relu ? std::max(sum + s.init, 0.0) : sum + s.init; };
  ASSERT_LE(std::abs(got - finish(s.rounded)), summing * (std::abs(s.init) + s.rounded_abs))
      << where << " against the rounded operands";
  ASSERT_LE(std::abs(got - finish(s.exact)),
            product * s.exact_abs + summing * (std::abs(s.init) + (1 + product) * s.exact_abs))
      << where << " against the unrounded operands";
}

std::vector<float> Random(size_t n, Rng& rng) {
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.Uniform(-1, 1));
  return v;
}

class Bf16KernelsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!Bf16Available()) GTEST_SKIP() << "no bf16 products here: " << Bf16Unavailable();
  }
};

const Epilogue kEpilogues[] = {Epilogue::kNone, Epilogue::kBias, Epilogue::kBiasRelu,
                               Epilogue::kReluMask};

struct Shape {
  int m, n, k;
};

// Every edge of the kernels: rows around their vectors (16) and panels (32), columns around the
// tiles (12) and n = 1, 128, 256, odd depths, and depths whose B takes several column blocks
// of the 64 KiB buffer (k = 1025: 31 columns a block).
std::vector<Shape> Shapes() {
  std::vector<Shape> shapes;
  for (int m : {1, 5, 16, 17, 31, 33, 47, 64}) {
    for (int n : {1, 2, 13, 128}) {
      for (int k : {1, 2, 3, 38, 39}) shapes.push_back({m, n, k});
    }
  }
  for (const Shape& s : {Shape{256, 128, 256}, Shape{256, 256, 255}, Shape{256, 128, 30},
                         Shape{30, 256, 256}, Shape{100, 128, 1025}, Shape{1, 256, 256}}) {
    shapes.push_back(s);
  }
  return shapes;
}

std::string Where(const Shape& s, Epilogue ep, const char* what) {
  return std::string(what) + " m " + std::to_string(s.m) + " n " + std::to_string(s.n) + " k " +
         std::to_string(s.k) + " epilogue " + std::to_string(static_cast<int>(ep));
}

// C = epilogue(op(A)·B) through GemmNNPanelsBf16 (A m × k) or GemmTNPanelsBf16 (A k × m, the
// product Aᵀ·B), packing; every element against both references, rows past m untouched.
void CheckPanelProduct(bool transposed) {
  Rng rng(transposed ? 12 : 11);
  for (const Shape& s : Shapes()) {
    const int lda = (transposed ? s.k : s.m) + 3, ldb = s.k + 1, ldc = s.m + 2, ldaux = s.m + 1;
    const std::vector<float> a = Random(static_cast<size_t>(lda) * (transposed ? s.m : s.k), rng);
    const std::vector<float> b = Random(static_cast<size_t>(ldb) * s.n, rng);
    const std::vector<float> bias = Random(s.m, rng);
    const std::vector<float> mask = Random(static_cast<size_t>(ldaux) * s.n, rng);
    std::vector<uint16_t> panels(static_cast<size_t>(PackedPanelsSizeBf16(s.m, s.k)));
    for (Epilogue ep : kEpilogues) {
      const float sentinel = 4321.0f;
      std::vector<float> c(static_cast<size_t>(ldc) * s.n, sentinel);
      const float* aux = ep == Epilogue::kReluMask ? mask.data() : bias.data();
      (transposed ? GemmTNPanelsBf16 : GemmNNPanelsBf16)(true, s.m, s.n, s.k, a.data(), lda,
                                                         panels.data(), b.data(), ldb, c.data(),
                                                         ldc, ep, aux, ldaux);
      const std::string where = Where(s, ep, transposed ? "TN" : "NN");
      for (int j = 0; j < s.n; ++j) {
        for (int i = 0; i < s.m; ++i) {
          const float got = c[i + static_cast<size_t>(j) * ldc];
          if (ep == Epilogue::kReluMask && !(mask[i + static_cast<size_t>(j) * ldaux] > 0)) {
            ASSERT_EQ(got, 0.0f) << where;
            continue;
          }
          Sums sums;
          if (ep == Epilogue::kBias || ep == Epilogue::kBiasRelu) sums.init = bias[i];
          for (int p = 0; p < s.k; ++p) {
            const float ap = transposed ? a[p + static_cast<size_t>(i) * lda]
                                        : a[i + static_cast<size_t>(p) * lda];
            sums.Add(ap, b[p + static_cast<size_t>(j) * ldb]);
          }
          ExpectNear(got, sums, s.k, ep == Epilogue::kBiasRelu, where);
        }
        for (int i = s.m; i < ldc; ++i) ASSERT_EQ(c[i + static_cast<size_t>(j) * ldc], sentinel);
      }
    }
  }
}

TEST_F(Bf16KernelsTest, ForwardProductMatchesBothReferencesForEveryEpilogue) {
  CheckPanelProduct(false);
}

TEST_F(Bf16KernelsTest, InputGradientProductMatchesBothReferencesForEveryEpilogue) {
  CheckPanelProduct(true);
}

TEST_F(Bf16KernelsTest, WeightGradientAccumulatesAndSumsRowsInFloat) {
  // depths over one pass (128) and odd, and n past one block of columns (256 at that depth)
  Rng rng(13);
  std::vector<Shape> shapes = Shapes();
  for (const Shape& s : {Shape{40, 300, 128}, Shape{33, 13, 129}, Shape{256, 38, 301}}) {
    shapes.push_back(s);
  }
  for (const Shape& s : shapes) {
    const int lda = s.m + 1, ldb = s.n + 2, ldc = s.m + 3;
    const std::vector<float> a = Random(static_cast<size_t>(lda) * s.k, rng);
    const std::vector<float> b = Random(static_cast<size_t>(ldb) * s.k, rng);
    const std::vector<float> c0 = Random(static_cast<size_t>(ldc) * s.n, rng);
    const std::vector<float> sums0 = Random(s.m, rng);
    std::vector<float> c = c0, row_sums = sums0;
    // the row sums over other columns than the product's: the last k − 1 (or none)
    const int sums_k = s.k - 1;
    GemmNTAccumulateBf16(s.m, s.n, s.k, a.data(), lda, b.data(), ldb, c.data(), ldc,
                         row_sums.data(), a.data() + lda, sums_k);
    const std::string where = Where(s, Epilogue::kNone, "NT");
    for (int j = 0; j < s.n; ++j) {
      for (int i = 0; i < ldc; ++i) {
        const size_t e = i + static_cast<size_t>(j) * ldc;
        if (i >= s.m) {
          ASSERT_EQ(c[e], c0[e]) << where;
          continue;
        }
        Sums sums;
        sums.init = c0[e];
        for (int p = 0; p < s.k; ++p) {
          sums.Add(a[i + static_cast<size_t>(p) * lda], b[j + static_cast<size_t>(p) * ldb]);
        }
        ExpectNear(c[e], sums, s.k, false, where);
      }
    }
    // the bias gradient's sums are float's, of the unrounded values, one column after another
    for (int i = 0; i < s.m; ++i) {
      float sum = sums0[i];
      for (int p = 1; p < s.k; ++p) sum += a[i + static_cast<size_t>(p) * lda];
      ASSERT_EQ(row_sums[i], sum) << where << " row " << i;
    }
  }
}

TEST_F(Bf16KernelsTest, KeptPanelsGiveThePackingCallsBits) {
  // a second B through the panels an earlier call packed gives the bits of packing again, and
  // nothing is written past PackedPanelsSizeBf16
  Rng rng(14);
  for (const Shape& s : Shapes()) {
    for (const bool transposed : {false, true}) {
      const int lda = transposed ? s.k : s.m;
      const std::vector<float> a = Random(static_cast<size_t>(lda) * (transposed ? s.m : s.k), rng);
      const std::vector<float> bias = Random(s.m, rng);
      const uint16_t guard = 0xabcd;
      std::vector<uint16_t> kept(static_cast<size_t>(PackedPanelsSizeBf16(s.m, s.k)) + 64, guard);
      std::vector<uint16_t> fresh = kept;
      const auto product = transposed ? GemmTNPanelsBf16 : GemmNNPanelsBf16;
      for (const bool pack : {true, false}) {
        const std::vector<float> b = Random(static_cast<size_t>(s.k) * s.n, rng);
        std::vector<float> want(static_cast<size_t>(s.m) * s.n), got = want;
        product(true, s.m, s.n, s.k, a.data(), lda, fresh.data(), b.data(), s.k, want.data(), s.m,
                Epilogue::kBiasRelu, bias.data(), 0);
        product(pack, s.m, s.n, s.k, a.data(), lda, kept.data(), b.data(), s.k, got.data(), s.m,
                Epilogue::kBiasRelu, bias.data(), 0);
        const std::string where = Where(s, Epilogue::kBiasRelu, transposed ? "TN" : "NN") +
                                  (pack ? " packing" : " packed");
        ASSERT_EQ(got, want) << where;
        for (size_t e = kept.size() - 64; e < kept.size(); ++e) ASSERT_EQ(kept[e], guard) << where;
      }
    }
  }
}

TEST_F(Bf16KernelsTest, ProductsSplitAcrossThreadsGiveOneThreadsBits) {
  // large enough to split by rows of C, in parts of uneven size (300 rows: 10 blocks of 32 less 20)
  Rng rng(15);
  const int m = 300, n = 128, k = 255;
  const std::vector<float> a = Random(static_cast<size_t>(m) * k, rng);
  const std::vector<float> b = Random(static_cast<size_t>(k) * n, rng);
  const std::vector<float> bt = Random(static_cast<size_t>(m) * k, rng);
  const std::vector<float> bias = Random(m, rng);
  std::vector<float> runs[2];
  for (int threads : {1, 2}) {
    SetThreads(threads);
    std::vector<uint16_t> panels(static_cast<size_t>(PackedPanelsSizeBf16(m, k)));
    std::vector<float> nn(static_cast<size_t>(m) * n), tn(static_cast<size_t>(m) * n);
    std::vector<float> nt(static_cast<size_t>(m) * m, 0.5f), sums(m, 0.f);
    GemmNNPanelsBf16(true, m, n, k, a.data(), m, panels.data(), b.data(), k, nn.data(), m,
                     Epilogue::kBiasRelu, bias.data(), 0);
    GemmTNPanelsBf16(true, m, n, k, a.data(), k, panels.data(), b.data(), k, tn.data(), m,
                     Epilogue::kNone, nullptr, 0);
    GemmNTAccumulateBf16(m, m, k, a.data(), m, bt.data(), m, nt.data(), m, sums.data(), a.data(),
                         k);
    std::vector<float>& all = runs[threads - 1];
    for (const std::vector<float>* part : {&nn, &tn, &nt, &sums}) {
      all.insert(all.end(), part->begin(), part->end());
    }
  }
  SetThreads(1);
  ASSERT_EQ(runs[0].size(), runs[1].size());
  EXPECT_EQ(std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * sizeof(float)), 0);
}

}  // namespace
}  // namespace cher::nn::internal
