// Tests common/nn/precision.cc and an Mlp at Precision::kBf16 (common/nn/mlp.cc): the same bits
// at 1 and 2 threads and in pieces, and gradients against finite differences within the bound
// bf16 rounding allows.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/mlp.h"
#include "common/nn/precision.h"
#include "common/nn/threads.h"
#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::nn {
namespace {

using MatrixD = Eigen::MatrixXd;

MlpShape Net(int in, std::vector<int> hidden, int out, bool tanh_scaled = false) {
  MlpShape shape;
  shape.input_dim = in;
  shape.hidden = std::move(hidden);
  shape.output_dim = out;
  if (tanh_scaled) {
    shape.output = OutputActivation::kTanhScaled;
    shape.output_low.assign(out, -2.0f);
    shape.output_high.assign(out, 1.0f);
  }
  return shape;
}

Matrix Uniform(int rows, int cols, Rng& rng) {
  Matrix m(rows, cols);
  for (int64_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.Uniform(-1, 1));
  return m;
}

TEST(PrecisionTest, NamesParseBackAndOthersAreRefused) {
  for (Precision p : {Precision::kFp32, Precision::kBf16}) {
    EXPECT_EQ(ParsePrecision(PrecisionName(p)), p);
  }
  try {
    ParsePrecision("fp16");
    ADD_FAILURE() << "fp16 parsed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fp32 or bf16, got 'fp16'"), std::string::npos)
        << e.what();
  }
  Mlp net(Net(3, {4}, 1));
  EXPECT_EQ(net.precision(), Precision::kFp32);
  CheckPrecisionAvailable(Precision::kFp32);
  net.SetPrecision(Precision::kFp32);
  if (Bf16Available()) {
    net.SetPrecision(Precision::kBf16);
    EXPECT_EQ(net.precision(), Precision::kBf16);
  } else {
    EXPECT_THROW(net.SetPrecision(Precision::kBf16), Error);
  }
}

class MlpBf16Test : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!Bf16Available()) GTEST_SKIP() << "this CPU or build has no bf16 products";
  }
};

// The output, parameter gradients and input gradient of a whole pass, or of pieces split at
// `bounds`, as flat floats.
std::vector<float> Bits(Mlp& net, const Matrix& x, const Matrix& r, std::vector<int> bounds) {
  net.ZeroGrad();
  Matrix y, dx;
  if (bounds.empty()) {
    y = net.Forward(x);
    dx = net.Backward(r, kParamGrads | kInputGrads);
  } else {
    net.BeginForward(static_cast<int>(x.cols()));
    for (size_t p = 0; p + 1 < bounds.size(); ++p) {
      net.ForwardColumns(x, bounds[p], bounds[p + 1] - bounds[p]);
    }
    y = net.output();
    for (size_t p = 0; p + 1 < bounds.size(); ++p) {
      dx = net.BackwardColumns(r, bounds[p], bounds[p + 1] - bounds[p], kParamGrads | kInputGrads);
    }
  }
  std::vector<float> bits(y.data(), y.data() + y.size());
  bits.insert(bits.end(), net.grads().data(), net.grads().data() + net.grads().size());
  bits.insert(bits.end(), dx.data(), dx.data() + dx.size());
  return bits;
}

TEST_F(MlpBf16Test, ThreadsAndPiecesGiveTheWholeOneThreadPassesBits) {
  // the TD3 critic and actor at batch 128: products large enough to split across 2 threads;
  // pieces ending at odd columns (31, 77), one a single column, whose weight-gradient pairs
  // straddle them
  for (const MlpShape& shape : {Net(38, {256, 256}, 1), Net(30, {256, 256}, 8, true)}) {
    Rng rng(31);
    Mlp net(shape);
    net.Initialize(rng);
    const Matrix x = Uniform(shape.input_dim, 128, rng);
    const Matrix r = Uniform(shape.output_dim, 128, rng);
    const std::vector<float> fp32 = Bits(net, x, r, {});
    net.SetPrecision(Precision::kBf16);
    const std::vector<float> whole = Bits(net, x, r, {});
    EXPECT_NE(whole, fp32) << "the bf16 pass gave float's bits";
    const std::vector<int> bounds = {0, 31, 32, 77, 128};
    for (int threads : {1, 2}) {
      SetThreads(threads);
      EXPECT_TRUE(Bits(net, x, r, {}) == whole) << threads << " threads, whole";
      EXPECT_TRUE(Bits(net, x, r, bounds) == whole) << threads << " threads, pieces";
    }
    SetThreads(1);
    net.SetPrecision(Precision::kFp32);
    EXPECT_TRUE(Bits(net, x, r, {}) == fp32) << "back at fp32";
  }
}

// The hidden layers' ReLU patterns of the double forward pass of `params` (the documented flat
// layout, a linear output), and its output.
MatrixD Forward(const MlpShape& shape, const Eigen::VectorXd& params, const MatrixD& x,
                std::vector<MatrixD>* masks) {
  std::vector<int> widths = {shape.input_dim};
  widths.insert(widths.end(), shape.hidden.begin(), shape.hidden.end());
  widths.push_back(shape.output_dim);
  MatrixD a = x;
  int64_t at = 0;
  if (masks) masks->clear();
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    const int in = widths[l], out = widths[l + 1];
    const MatrixD w = Eigen::Map<const MatrixD>(params.data() + at, out, in);
    const MatrixD z = (w * a).colwise() + params.segment(at + int64_t{in} * out, out);
    at += int64_t{in} * out + out;
    if (l + 2 == widths.size()) return z;
    if (masks) masks->push_back((z.array() > 0).cast<double>().matrix());
    a = z.cwiseMax(0.0);
  }
  return a;
}

// Random weights U(±1/√in), then layer by layer each hidden bias ±(1.1·max over the batch of
// Σ|w·a| + 0.1), its sign drawn: every hidden pre-activation is then at least 10 % of its
// Σ|w·a| plus 0.1 from zero, far beyond what bf16 rounding moves it (a few %, below), so the
// bf16 pass and the double one share every ReLU pattern, and a finite-difference step crosses
// no kink.
Eigen::VectorXd ParamsAwayFromKinks(const MlpShape& shape, const MatrixD& x, int64_t count,
                                    Rng& rng) {
  Eigen::VectorXd params(count);
  std::vector<int> widths = {shape.input_dim};
  widths.insert(widths.end(), shape.hidden.begin(), shape.hidden.end());
  widths.push_back(shape.output_dim);
  MatrixD a = x;
  int64_t at = 0;
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    const int in = widths[l], out = widths[l + 1];
    const double limit = 1 / std::sqrt(static_cast<double>(in));
    for (int64_t i = 0; i < int64_t{in} * out; ++i) params[at + i] = rng.Uniform(-limit, limit);
    const MatrixD w = Eigen::Map<const MatrixD>(params.data() + at, out, in);
    const MatrixD reach = w.cwiseAbs() * a.cwiseAbs();
    at += int64_t{in} * out;
    for (int i = 0; i < out; ++i) {
      const bool hidden = l + 2 < widths.size();
      const double margin = 1.1 * reach.row(i).maxCoeff() + 0.1;
      params[at + i] = !hidden ? rng.Uniform(-1, 1) : (rng.Uniform() < 0.5 ? margin : -margin);
    }
    a = ((w * a).colwise() + params.segment(at, out)).cwiseMax(0.0);
    at += out;
  }
  return params;
}

// What bounds each gradient's bf16 error: the same backward pass on absolute values (|W|, |b|,
// |x|, |dL/dy|, the shared ReLU masks), in the flat layout (parameters, then the input's).
Eigen::VectorXd AbsoluteGradients(const MlpShape& shape, const Eigen::VectorXd& params,
                                  const MatrixD& x, const MatrixD& r,
                                  const std::vector<MatrixD>& masks) {
  std::vector<int> widths = {shape.input_dim};
  widths.insert(widths.end(), shape.hidden.begin(), shape.hidden.end());
  widths.push_back(shape.output_dim);
  const size_t layers = widths.size() - 1;
  std::vector<MatrixD> a = {x.cwiseAbs()};
  std::vector<int64_t> offsets;
  int64_t at = 0;
  for (size_t l = 0; l < layers; ++l) {
    const int in = widths[l], out = widths[l + 1];
    offsets.push_back(at);
    const MatrixD w = Eigen::Map<const MatrixD>(params.data() + at, out, in).cwiseAbs();
    const Eigen::VectorXd b = params.segment(at + int64_t{in} * out, out).cwiseAbs();
    at += int64_t{in} * out + out;
    if (l + 1 < layers) a.push_back(((w * a.back()).colwise() + b).cwiseProduct(masks[l]));
  }
  Eigen::VectorXd grads(at + x.size());
  MatrixD delta = r.cwiseAbs();
  for (size_t l = layers; l-- > 0;) {
    const int in = widths[l], out = widths[l + 1];
    const MatrixD w = Eigen::Map<const MatrixD>(params.data() + offsets[l], out, in).cwiseAbs();
    Eigen::Map<MatrixD>(grads.data() + offsets[l], out, in) = delta * a[l].transpose();
    grads.segment(offsets[l] + int64_t{in} * out, out) = delta.rowwise().sum();
    delta = w.transpose() * delta;
    if (l > 0) delta = delta.cwiseProduct(masks[l - 1]);
  }
  grads.tail(x.size()) = Eigen::Map<const Eigen::VectorXd>(delta.data(), delta.size());
  return grads;
}

// Central differences in double of L = Σ r ⊙ f(θ, x) against the bf16 pass's parameter and
// input gradients. Each gradient is a chain of at most H + 1 products (H hidden layers, all
// bf16; the output layer stays float): H of them round both operands (each term's relative
// error ≤ (1 + 2^-8)² − 1 < 2^-7 + 2^-16) and every one sums in float (≤ (k + 2)·2^-24 ≤ 2^-15
// of Σ|terms| here), so per product ε = 2^-7 + 2^-14 covers both. Carried through the later
// products, errors grow no faster than the absolute-value pass (AbsoluteGradients, M): the
// error is at most ((1 + ε)^(H + 1) − 1)·M, above the float tolerance of the float tests
// (1e-3 relative plus 1e-5 of the largest gradient).
void CheckBf16Gradients(const MlpShape& shape, int batch, uint64_t seed) {
  Rng rng(seed);
  Mlp net(shape);
  const MatrixD x = Uniform(shape.input_dim, batch, rng).cast<double>();
  const MatrixD r = Uniform(shape.output_dim, batch, rng).cast<double>();
  const Eigen::VectorXd params = ParamsAwayFromKinks(shape, x, net.num_params(), rng);
  const Eigen::VectorXf params_f = params.cast<float>();
  net.SetParams({params_f.data(), static_cast<size_t>(params_f.size())});
  // the double passes from the float parameters, so the check sees what the net holds (x and
  // r are floats already)
  const Eigen::VectorXd held = params_f.cast<double>();
  net.SetPrecision(Precision::kBf16);
  net.Forward(x.cast<float>());
  net.ZeroGrad();
  const Matrix dx = net.Backward(r.cast<float>(), kParamGrads | kInputGrads);
  Eigen::VectorXd analytic(net.num_params() + dx.size());
  analytic << net.grads().cast<double>(),
      Eigen::Map<const Eigen::VectorXf>(dx.data(), dx.size()).cast<double>();

  std::vector<MatrixD> masks;
  Forward(shape, held, x, &masks);
  const Eigen::VectorXd bound = AbsoluteGradients(shape, held, x, r, masks);
  const double eps = 0x1p-7 + 0x1p-14;
  const double growth = std::pow(1 + eps, static_cast<double>(shape.hidden.size()) + 1) - 1;
  const double scale = analytic.cwiseAbs().maxCoeff();
  Eigen::VectorXd point(analytic.size());
  point << held, Eigen::Map<const Eigen::VectorXd>(x.data(), x.size());
  const auto loss = [&](const Eigen::VectorXd& p, std::vector<MatrixD>* pattern) {
    const MatrixD xp = Eigen::Map<const MatrixD>(p.data() + held.size(), shape.input_dim, batch);
    return (Forward(shape, p.head(held.size()), xp, pattern).array() * r.array()).sum();
  };
  const double h = 1e-5;
  int checked = 0;
  double worst = 0;  // the largest error as a fraction of its bf16 bound
  std::vector<MatrixD> plus_masks, minus_masks;
  for (int64_t i = 0; i < point.size(); ++i) {
    const double saved = point[i];
    point[i] = saved + h;
    const double plus = loss(point, &plus_masks);
    point[i] = saved - h;
    const double minus = loss(point, &minus_masks);
    point[i] = saved;
    ASSERT_TRUE(plus_masks == masks && minus_masks == masks) << "a step crossed a kink at " << i;
    const double numeric = (plus - minus) / (2 * h);
    const double float_tolerance = 1e-3 * std::abs(numeric) + 1e-5 * scale;
    const double error = std::abs(analytic[i] - numeric);
    EXPECT_LE(error, float_tolerance + growth * bound[i]) << "coordinate " << i;
    if (bound[i] > 0) worst = std::max(worst, (error - float_tolerance) / (growth * bound[i]));
    ++checked;
  }
  EXPECT_EQ(checked, point.size());
  ::testing::Test::RecordProperty("worst_fraction_of_bound", std::to_string(worst));
}

TEST_F(MlpBf16Test, DeepCriticGradientsMatchFiniteDifferences) {
  CheckBf16Gradients(Net(11, {20, 17, 13}, 1), 7, 41);
}

TEST_F(MlpBf16Test, WideLayersWithOddSizesMatchFiniteDifferences) {
  CheckBf16Gradients(Net(38, {37, 45}, 9), 13, 42);
}

TEST_F(MlpBf16Test, FullPanelsMatchFiniteDifferences) {
  CheckBf16Gradients(Net(33, {64}, 2), 33, 43);
}

TEST_F(MlpBf16Test, AnEncoderKeepsItsConvolutionsFloatAndItsDenseLayersFollow) {
  MlpShape shape = Net(6 * 6 + 2, {40}, 2);
  shape.conv = ConvShape{{6, 6, 1}, {{3, 3, 1}}, Padding::kValid};
  Rng rng(44);
  Mlp net(shape);
  net.Initialize(rng);
  const Matrix x = Uniform(shape.input_dim, 9, rng);
  const Matrix r = Uniform(2, 9, rng);
  const std::vector<float> fp32 = Bits(net, x, r, {});
  net.SetPrecision(Precision::kBf16);
  const std::vector<float> bf16 = Bits(net, x, r, {});
  ASSERT_EQ(bf16.size(), fp32.size());
  EXPECT_NE(bf16, fp32);
  double largest = 0, worst = 0;
  for (size_t i = 0; i < fp32.size(); ++i) {
    largest = std::max(largest, std::abs(double{fp32[i]}));
    worst = std::max(worst, std::abs(double{bf16[i]} - fp32[i]));
  }
  // a loose sanity bound: bf16 rounds each operand by 2^-8 of it
  EXPECT_LT(worst, 0x1p-4 * largest);
  SetThreads(2);
  EXPECT_TRUE(Bits(net, x, r, {}) == bf16);
  SetThreads(1);
}

}  // namespace
}  // namespace cher::nn
