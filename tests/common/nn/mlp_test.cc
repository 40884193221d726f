// Tests common/nn/mlp.cc.
#include "common/nn/mlp.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::nn {
namespace {

using MatrixD = Eigen::MatrixXd;
using VectorD = Eigen::VectorXd;

// Expects `fn` to throw cher::Error whose message contains `part`.
template <typename Fn>
void ExpectErrorContaining(Fn fn, const std::string& part) {
  try {
    fn();
    ADD_FAILURE() << "expected cher::Error containing '" << part << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

MlpShape Shape(int in, std::vector<int> hidden, int out, bool tanh_scaled) {
  MlpShape shape;
  shape.input_dim = in;
  shape.hidden = std::move(hidden);
  shape.output_dim = out;
  if (tanh_scaled) {
    shape.output = OutputActivation::kTanhScaled;
    for (int i = 0; i < out; ++i) {
      shape.output_low.push_back(-1.0f - 0.5f * i);
      shape.output_high.push_back(2.0f + 0.25f * i);
    }
  }
  return shape;
}

Matrix RandomMatrix(int rows, int cols, Rng& rng, double half_range = 1.0) {
  Matrix m(rows, cols);
  for (int j = 0; j < cols; ++j) {
    for (int i = 0; i < rows; ++i)
      m(i, j) = static_cast<float>(rng.Uniform(-half_range, half_range));
  }
  return m;
}

// Parameters of a size that makes every gradient visible (the authors' output init is tiny).
void RandomizeParams(Mlp& dut, Rng& rng) {
  std::vector<float> flat(dut.num_params());
  for (float& p : flat) p = static_cast<float>(rng.Uniform(-0.5, 0.5));
  dut.SetParams(flat);
}

// An independent double-precision forward pass straight from the documented flat layout (each
// layer: weights out × in column-major, then bias). `pattern` receives the sign of every hidden
// pre-activation, so finite differences can skip coordinates whose step crosses a ReLU kink.
MatrixD ReferenceForward(const MlpShape& shape, const VectorD& params, const MatrixD& input,
                         std::vector<bool>* pattern = nullptr) {
  std::vector<int> widths = {shape.input_dim};
  widths.insert(widths.end(), shape.hidden.begin(), shape.hidden.end());
  widths.push_back(shape.output_dim);
  MatrixD a = input;
  int64_t offset = 0;
  if (pattern) pattern->clear();
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    const int in = widths[l], out = widths[l + 1];
    Eigen::Map<const MatrixD> w(params.data() + offset, out, in);
    Eigen::Map<const VectorD> b(params.data() + offset + in * out, out);
    offset += static_cast<int64_t>(in) * out + out;
    MatrixD z = (w * a).colwise() + b;
    if (l + 2 < widths.size()) {
      if (pattern) {
        for (int64_t i = 0; i < z.size(); ++i) pattern->push_back(z.data()[i] > 0);
      }
      a = z.cwiseMax(0.0);
    } else if (shape.output == OutputActivation::kTanhScaled) {
      for (int i = 0; i < out; ++i) {
        const double lo = shape.output_low[i], hi = shape.output_high[i];
        for (int j = 0; j < z.cols(); ++j) {
          z(i, j) = lo + (std::tanh(z(i, j)) + 1.0) / 2.0 * (hi - lo);
        }
      }
      a = z;
    } else {
      a = z;
    }
  }
  EXPECT_EQ(offset, params.size());
  return a;
}

struct FdResult {
  int checked = 0;
  int skipped = 0;  // steps that crossed a ReLU kink
};

// Central differences in double of L = Σ r ⊙ f(θ, x) against the float analytic gradient, for
// every coordinate of `point` (parameters or inputs). Tolerance: 1e-3 relative plus 1e-5 of the
// largest gradient (float accumulation over a few hundred terms is good to ~1e-6).
template <typename Eval>
FdResult CheckGradient(VectorD point, const Eigen::Ref<const Eigen::VectorXf>& analytic, Eval eval,
                       const std::string& what) {
  const double h = 1e-5;
  FdResult result;
  std::vector<bool> base_pattern, plus_pattern, minus_pattern;
  eval(point, &base_pattern);
  const double scale = std::max(1e-6, static_cast<double>(analytic.cwiseAbs().maxCoeff()));
  for (int64_t i = 0; i < point.size(); ++i) {
    const double saved = point[i];
    point[i] = saved + h;
    const double plus = eval(point, &plus_pattern);
    point[i] = saved - h;
    const double minus = eval(point, &minus_pattern);
    point[i] = saved;
    if (plus_pattern != base_pattern || minus_pattern != base_pattern) {
      ++result.skipped;
      continue;
    }
    const double numeric = (plus - minus) / (2 * h);
    EXPECT_NEAR(analytic[i], numeric, 1e-3 * std::abs(numeric) + 1e-5 * scale)
        << what << " coordinate " << i;
    ++result.checked;
  }
  return result;
}

// Full parameter and input gradient check of one network shape.
void CheckNetworkGradients(const MlpShape& shape, int batch, uint64_t seed) {
  Rng rng(seed);
  Mlp dut(shape);
  RandomizeParams(dut, rng);
  const Matrix x = RandomMatrix(shape.input_dim, batch, rng, 1.5);
  const Matrix r = RandomMatrix(shape.output_dim, batch, rng);

  const Matrix& y = dut.Forward(x);
  const MatrixD y_ref = ReferenceForward(shape, dut.params().cast<double>(), x.cast<double>());
  ASSERT_EQ(y.rows(), shape.output_dim);
  ASSERT_EQ(y.cols(), batch);
  EXPECT_LT((y.cast<double>() - y_ref).cwiseAbs().maxCoeff(),
            1e-5 * (1 + y_ref.cwiseAbs().maxCoeff()));

  dut.ZeroGrad();
  const Matrix dx = dut.Backward(r, kParamGrads | kInputGrads);
  ASSERT_EQ(dx.rows(), shape.input_dim);
  ASSERT_EQ(dx.cols(), batch);

  const MatrixD rd = r.cast<double>();
  const MatrixD xd = x.cast<double>();
  const VectorD pd = dut.params().cast<double>();
  auto loss_params = [&](const VectorD& p, std::vector<bool>* pattern) {
    return (ReferenceForward(shape, p, xd, pattern).array() * rd.array()).sum();
  };
  FdResult params = CheckGradient(pd, dut.grads(), loss_params, "parameter");
  auto loss_input = [&](const VectorD& flat_x, std::vector<bool>* pattern) {
    const MatrixD xm = Eigen::Map<const MatrixD>(flat_x.data(), shape.input_dim, batch);
    return (ReferenceForward(shape, pd, xm, pattern).array() * rd.array()).sum();
  };
  const VectorD flat_x = Eigen::Map<const VectorD>(xd.data(), xd.size());
  const Eigen::VectorXf flat_dx = Eigen::Map<const Eigen::VectorXf>(dx.data(), dx.size());
  FdResult inputs = CheckGradient(flat_x, flat_dx, loss_input, "input");
  // a kink crossing at h = 1e-5 is rare; many would mean the check proved little
  EXPECT_LE(params.skipped, params.checked / 20 + 1);
  EXPECT_LE(inputs.skipped, inputs.checked / 20 + 1);
  EXPECT_GT(params.checked, 0);
  EXPECT_GT(inputs.checked, 0);
}

TEST(MlpTest, LinearLayerGradientsMatchFiniteDifferences) {
  CheckNetworkGradients(Shape(5, {}, 3, false), 4, 1);
}

TEST(MlpTest, TanhScaledLayerGradientsMatchFiniteDifferences) {
  CheckNetworkGradients(Shape(6, {}, 4, true), 3, 2);
}

TEST(MlpTest, ReluHiddenLinearOutputGradientsMatchFiniteDifferences) {
  CheckNetworkGradients(Shape(7, {9}, 2, false), 5, 3);
}

TEST(MlpTest, ReluHiddenTanhOutputGradientsMatchFiniteDifferences) {
  CheckNetworkGradients(Shape(7, {10}, 3, true), 5, 4);
}

TEST(MlpTest, DeepCriticGradientsMatchFiniteDifferences) {
  CheckNetworkGradients(Shape(11, {20, 17, 13}, 1, false), 7, 5);
}

TEST(MlpTest, DeepActorGradientsMatchFiniteDifferences) {
  CheckNetworkGradients(Shape(9, {19, 23, 12}, 5, true), 6, 6);
}

TEST(MlpTest, WideLayersWithOddSizesMatchFiniteDifferences) {
  // sizes that exercise every kernel edge (row blocks, column remainders) at once
  CheckNetworkGradients(Shape(38, {37, 45}, 9, false), 13, 7);
}

// Parameter and input gradients of L = Σ r ⊙ f(x) by backpropagation in double, straight from
// the documented layout: the reference for full-size networks, where finite differences over
// every parameter would take too long.
void ReferenceBackward(const MlpShape& shape, const VectorD& params, const MatrixD& x,
                       const MatrixD& r, VectorD* grads, MatrixD* input_grad) {
  std::vector<int> widths = {shape.input_dim};
  widths.insert(widths.end(), shape.hidden.begin(), shape.hidden.end());
  widths.push_back(shape.output_dim);
  const size_t layers = widths.size() - 1;
  std::vector<MatrixD> a = {x};
  std::vector<int64_t> offsets;
  int64_t offset = 0;
  MatrixD z_out;
  for (size_t l = 0; l < layers; ++l) {
    const int in = widths[l], out = widths[l + 1];
    offsets.push_back(offset);
    Eigen::Map<const MatrixD> w(params.data() + offset, out, in);
    Eigen::Map<const VectorD> b(params.data() + offset + in * out, out);
    offset += static_cast<int64_t>(in) * out + out;
    const MatrixD z = (w * a.back()).colwise() + b;
    if (l + 1 < layers) {
      a.push_back(z.cwiseMax(0.0));
    } else {
      z_out = z;
    }
  }
  MatrixD delta = r;
  if (shape.output == OutputActivation::kTanhScaled) {
    for (int i = 0; i < shape.output_dim; ++i) {
      const double half = (shape.output_high[i] - shape.output_low[i]) / 2.0;
      for (int j = 0; j < delta.cols(); ++j) {
        const double t = std::tanh(z_out(i, j));
        delta(i, j) *= half * (1 - t * t);
      }
    }
  }
  *grads = VectorD::Zero(params.size());
  for (size_t l = layers; l-- > 0;) {
    const int in = widths[l], out = widths[l + 1];
    Eigen::Map<const MatrixD> w(params.data() + offsets[l], out, in);
    Eigen::Map<MatrixD>(grads->data() + offsets[l], out, in) = delta * a[l].transpose();
    grads->segment(offsets[l] + static_cast<int64_t>(in) * out, out) = delta.rowwise().sum();
    MatrixD back = w.transpose() * delta;
    if (l > 0) back = back.cwiseProduct((a[l].array() > 0).cast<double>().matrix());
    delta = back;
  }
  *input_grad = delta;
}

TEST(MlpTest, Td3SizedGradientsMatchDoubleBackpropAcrossBatchSizes) {
  Rng rng(14);
  for (bool tanh_scaled : {false, true}) {
    const MlpShape shape =
        tanh_scaled ? Shape(30, {256, 256}, 8, true) : Shape(38, {256, 256}, 1, false);
    Mlp dut(shape);
    RandomizeParams(dut, rng);
    dut.params() *= 0.2f;  // keeps activations of order one through 256-wide layers
    // the larger batch first: the smaller one then runs in workspaces sized for the larger
    for (int batch : {256, 128, 1}) {
      const Matrix x = RandomMatrix(shape.input_dim, batch, rng);
      const Matrix r = RandomMatrix(shape.output_dim, batch, rng);
      const MatrixD y_ref = ReferenceForward(shape, dut.params().cast<double>(), x.cast<double>());
      const Matrix& y = dut.Forward(x);
      EXPECT_LT((y.cast<double>() - y_ref).cwiseAbs().maxCoeff(),
                1e-5 * (1 + y_ref.cwiseAbs().maxCoeff()))
          << "batch " << batch;
      dut.ZeroGrad();
      const Matrix dx = dut.Backward(r, kParamGrads | kInputGrads);
      VectorD grads;
      MatrixD dx_ref;
      ReferenceBackward(shape, dut.params().cast<double>(), x.cast<double>(), r.cast<double>(),
                        &grads, &dx_ref);
      const double g_scale = grads.cwiseAbs().maxCoeff();
      EXPECT_LT((dut.grads().cast<double>() - grads).cwiseAbs().maxCoeff(), 1e-5 * g_scale)
          << "batch " << batch;
      const double x_scale = dx_ref.cwiseAbs().maxCoeff();
      EXPECT_LT((dx.cast<double>() - dx_ref).cwiseAbs().maxCoeff(), 1e-5 * x_scale)
          << "batch " << batch;
    }
  }
}

TEST(MlpTest, ParamGradsAccumulateAndInputGradsAloneLeaveThemAlone) {
  Rng rng(8);
  Mlp dut(Shape(4, {6, 5}, 2, true));
  RandomizeParams(dut, rng);
  const Matrix x = RandomMatrix(4, 3, rng);
  const Matrix r = RandomMatrix(2, 3, rng);
  dut.Forward(x);
  dut.ZeroGrad();
  EXPECT_EQ(dut.Backward(r).size(), 0);
  const Vector once = dut.grads();
  EXPECT_GT(once.cwiseAbs().maxCoeff(), 0.0f);
  dut.Backward(r, kParamGrads);
  EXPECT_LT((dut.grads() - 2 * once).cwiseAbs().maxCoeff(), 1e-6f * once.cwiseAbs().maxCoeff());
  const Matrix dx = dut.Backward(r, kInputGrads);
  EXPECT_EQ(dx.rows(), 4);
  EXPECT_LT((dut.grads() - 2 * once).cwiseAbs().maxCoeff(), 1e-6f * once.cwiseAbs().maxCoeff());
  dut.ZeroGrad();
  EXPECT_EQ(dut.grads().cwiseAbs().maxCoeff(), 0.0f);
}

TEST(MlpTest, InferMatchesForwardForEachSample) {
  Rng rng(9);
  for (bool tanh_scaled : {false, true}) {
    const MlpShape shape = Shape(30, {256, 256}, 8, tanh_scaled);
    Mlp dut(shape);
    RandomizeParams(dut, rng);
    const Matrix x = RandomMatrix(30, 5, rng);
    const Matrix y = dut.Forward(x);
    std::vector<float> out(8);
    for (int j = 0; j < 5; ++j) {
      const Vector xj = x.col(j);
      dut.Infer(std::span<const float>(xj.data(), 30), out);
      for (int i = 0; i < 8; ++i) EXPECT_NEAR(out[i], y(i, j), 1e-4f * (1 + std::abs(y(i, j))));
    }
  }
}

TEST(MlpTest, BatchSizeChangesGiveConsistentResults) {
  Rng rng(10);
  Mlp dut(Shape(5, {12, 7}, 3, false));
  RandomizeParams(dut, rng);
  const Matrix x = RandomMatrix(5, 9, rng);
  const Matrix full = dut.Forward(x);
  const Matrix part = dut.Forward(x.leftCols(2));
  ASSERT_EQ(part.cols(), 2);
  EXPECT_LT((part - full.leftCols(2)).cwiseAbs().maxCoeff(), 1e-6f);
  const Matrix again = dut.Forward(x);
  EXPECT_EQ(again, full);
  // more distinct sizes than the results kept per size, twice over, with input gradients
  const Matrix r = RandomMatrix(3, 9, rng);
  dut.Backward(r, kInputGrads);
  const Matrix full_dx = dut.Backward(r, kInputGrads);
  for (int round = 0; round < 2; ++round) {
    for (int batch = 1; batch <= 9; ++batch) {
      const Matrix& y = dut.Forward(x.leftCols(batch));
      ASSERT_EQ(y.cols(), batch);
      EXPECT_LT((y - full.leftCols(batch)).cwiseAbs().maxCoeff(), 1e-6f) << "batch " << batch;
      const Matrix& dx = dut.Backward(r.leftCols(batch), kInputGrads);
      ASSERT_EQ(dx.cols(), batch);
      EXPECT_LT((dx - full_dx.leftCols(batch)).cwiseAbs().maxCoeff(), 1e-6f) << "batch " << batch;
    }
  }
}

// The output, parameter gradients and input gradient of `dut` on (x, r) as flat floats.
std::vector<float> PassBits(Mlp& dut, const Matrix& output, const Matrix& input_grad) {
  std::vector<float> bits(output.data(), output.data() + output.size());
  bits.insert(bits.end(), dut.grads().data(), dut.grads().data() + dut.grads().size());
  bits.insert(bits.end(), input_grad.data(), input_grad.data() + input_grad.size());
  return bits;
}

TEST(MlpTest, PiecesOfColumnsGiveTheWholePassesBits) {
  // ragged pieces, one a single column, wide enough layers to reach the SIMD kernels' full
  // tiles; both output activations
  for (const bool tanh_scaled : {false, true}) {
    Rng rng(12);
    Mlp dut(Shape(19, {70, 33}, 3, tanh_scaled));
    RandomizeParams(dut, rng);
    const Matrix x = RandomMatrix(19, 71, rng);
    const Matrix r = RandomMatrix(3, 71, rng);
    dut.ZeroGrad();
    const Matrix y = dut.Forward(x);
    const Matrix dx = dut.Backward(r, kParamGrads | kInputGrads);
    const std::vector<float> whole = PassBits(dut, y, dx);

    dut.ZeroGrad();
    dut.BeginForward(71);
    const int bounds[] = {0, 30, 31, 48, 71};
    for (int p = 0; p + 1 < 5; ++p) dut.ForwardColumns(x, bounds[p], bounds[p + 1] - bounds[p]);
    const Matrix y_pieces = dut.output();
    Matrix dx_pieces;
    for (int p = 0; p + 1 < 5; ++p) {
      dx_pieces =
          dut.BackwardColumns(r, bounds[p], bounds[p + 1] - bounds[p], kParamGrads | kInputGrads);
    }
    EXPECT_TRUE(PassBits(dut, y_pieces, dx_pieces) == whole) << "tanh_scaled " << tanh_scaled;
  }
}

TEST(MlpTest, PiecesOutsideTheBatchOrOfAnEncodedImageAreRefused) {
  Mlp dut(Shape(3, {4}, 2, false));
  ExpectErrorContaining([&] { dut.ForwardColumns(Matrix::Zero(3, 4), 0, 2); }, "a batch begun");
  ExpectErrorContaining([&] { (void)dut.output(); }, "a Forward or BeginForward first");
  ExpectErrorContaining([&] { dut.BeginForward(0); }, "at least one column, got 0");
  dut.BeginForward(4);
  ExpectErrorContaining([&] { dut.ForwardColumns(Matrix::Zero(3, 4), 3, 2); },
                        "columns [3, 5) are not within the batch of 4");
  ExpectErrorContaining([&] { dut.ForwardColumns(Matrix::Zero(3, 3), 0, 2); },
                        "the batch's input, 3 × 4, got 3 × 3");
  dut.ForwardColumns(Matrix::Zero(3, 4), 0, 4);
  ExpectErrorContaining([&] { dut.BackwardColumns(Matrix::Zero(2, 4), -1, 2, kParamGrads); },
                        "columns [-1, 1)");

  MlpShape encoded = Shape(6 * 6 + 2, {4}, 2, false);
  encoded.conv = ConvShape{{6, 6, 1}, {{2, 3, 1}}, Padding::kValid};
  Mlp image_net(encoded);
  image_net.BeginForward(4);
  ExpectErrorContaining([&] { image_net.ForwardColumns(Matrix::Zero(38, 4), 0, 2); },
                        "with an image encoder takes the whole batch only");
}

TEST(MlpTest, TanhScaledOutputStaysWithinBounds) {
  Rng rng(11);
  const MlpShape shape = Shape(3, {8}, 4, true);
  Mlp dut(shape);
  RandomizeParams(dut, rng);
  const Matrix y = dut.Forward(RandomMatrix(3, 50, rng, 100.0));
  for (int i = 0; i < 4; ++i) {
    EXPECT_GE(y.row(i).minCoeff(), shape.output_low[i]);
    EXPECT_LE(y.row(i).maxCoeff(), shape.output_high[i]);
  }
}

TEST(MlpTest, InitializationFollowsTheAuthorsRanges) {
  const MlpShape shape = Shape(400, {300, 200}, 6, false);
  Mlp dut(shape);
  Rng rng(12);
  dut.Initialize(rng);
  const std::vector<int> widths = {400, 300, 200, 6};
  int64_t offset = 0;
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    const int in = widths[l], out = widths[l + 1];
    const int64_t n = static_cast<int64_t>(in) * out;
    const bool last = l + 2 == widths.size();
    const double limit = last ? 3e-3 : std::sqrt(1.0 / in);
    const Eigen::ArrayXd w = dut.params().segment(offset, n).cast<double>().array();
    // U(±limit): inside the range, reaching close to both ends, mean 0 and variance limit²/3
    EXPECT_LE(w.abs().maxCoeff(), limit) << "layer " << l;
    EXPECT_GT(w.maxCoeff(), 0.99 * limit) << "layer " << l;
    EXPECT_LT(w.minCoeff(), -0.99 * limit) << "layer " << l;
    const double mean = w.mean();
    const double var = (w - mean).square().mean();
    const double expected_var = limit * limit / 3;
    EXPECT_LT(std::abs(mean), 5 * std::sqrt(expected_var / n)) << "layer " << l;
    // the sample variance of a uniform has relative sd sqrt(0.8/n): allow 5 sd
    EXPECT_NEAR(var / expected_var, 1.0, 5 * std::sqrt(0.8 / n)) << "layer " << l;
    EXPECT_EQ(dut.params().segment(offset + n, out).cwiseAbs().maxCoeff(), 0.0f) << "layer " << l;
    offset += n + out;
  }
  EXPECT_EQ(offset, dut.num_params());
}

TEST(MlpTest, SameSeedSameNetworkDifferentSeedDifferentNetwork) {
  const MlpShape shape = Shape(10, {16, 16}, 2, true);
  Mlp a(shape), b(shape), c(shape);
  Rng ra(77), rb(77), rc(78);
  a.Initialize(ra);
  b.Initialize(rb);
  c.Initialize(rc);
  EXPECT_EQ(a.params(), b.params());
  EXPECT_NE(a.params(), c.params());
  EXPECT_GT((a.params() - c.params()).cwiseAbs().maxCoeff(), 1e-3f);
}

TEST(MlpTest, ParameterCountAndLayout) {
  Mlp dut(Shape(38, {256, 256}, 1, false));
  EXPECT_EQ(dut.num_params(), 38 * 256 + 256 + 256 * 256 + 256 + 256 + 1);
  EXPECT_EQ(dut.grads().size(), dut.num_params());
  EXPECT_EQ(dut.input_dim(), 38);
  EXPECT_EQ(dut.output_dim(), 1);
}

TEST(MlpTest, SetParamsCopiesExactly) {
  Mlp dut(Shape(3, {4}, 2, false));
  std::vector<float> flat(dut.num_params());
  for (size_t i = 0; i < flat.size(); ++i) flat[i] = 0.1f * static_cast<float>(i) - 1.0f;
  dut.SetParams(flat);
  for (size_t i = 0; i < flat.size(); ++i) EXPECT_EQ(dut.params()[i], flat[i]);
}

TEST(MlpTest, PolyakUpdateIsExact) {
  Mlp source(Shape(3, {5}, 2, false)), dut(Shape(3, {5}, 2, false));
  // dyadic values and τ = 1/4: every product and sum is exact in float, so the result must be
  // bit-equal to the formula whatever the evaluation order
  std::vector<float> s(source.num_params()), t(source.num_params());
  for (size_t i = 0; i < s.size(); ++i) {
    s[i] = static_cast<float>(i % 7) * 0.5f - 1.0f;
    t[i] = static_cast<float>(i % 5) * 0.25f + 2.0f;
  }
  source.SetParams(s);
  dut.SetParams(t);
  PolyakUpdate(source, 0.25f, &dut);
  for (size_t i = 0; i < s.size(); ++i) EXPECT_EQ(dut.params()[i], 0.25f * s[i] + 0.75f * t[i]);
  // random values with TD3's τ: within one rounding of the formula
  Rng rng(13);
  RandomizeParams(source, rng);
  RandomizeParams(dut, rng);
  const Vector before = dut.params();
  PolyakUpdate(source, 5e-3f, &dut);
  for (int64_t i = 0; i < dut.num_params(); ++i) {
    const double expected = 5e-3 * source.params()[i] + (1 - 5e-3) * before[i];
    EXPECT_NEAR(dut.params()[i], expected, 2e-7 * (std::abs(expected) + 1e-3));
  }
  PolyakUpdate(source, 1.0f, &dut);
  EXPECT_EQ(dut.params(), source.params());
}

TEST(MlpTest, AllFiniteFindsEveryInfinityAndNaNAndNothingElse) {
  // lengths around the vector width, so a value is tried in the vectorised body and in the tail
  const float non_finite[] = {
      std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
      std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::quiet_NaN(),
      std::numeric_limits<float>::signaling_NaN()};
  for (int n : {1, 7, 8, 9, 31, 100}) {
    Vector x(n);
    for (int i = 0; i < n; ++i) x[i] = static_cast<float>(i) - 3.5f;
    // the largest, the smallest normal and subnormal values and both zeros are finite
    x[0] = std::numeric_limits<float>::max();
    x[n - 1] = -std::numeric_limits<float>::denorm_min();
    if (n > 2) x[1] = std::numeric_limits<float>::min();
    if (n > 3) x[2] = -0.0f;
    EXPECT_TRUE(AllFinite(x)) << n;
    for (int at = 0; at < n; ++at) {
      for (float bad : non_finite) {
        Vector y = x;
        y[at] = bad;
        EXPECT_FALSE(AllFinite(y)) << "length " << n << ", " << bad << " at " << at;
      }
    }
  }
  EXPECT_TRUE(AllFinite(Vector(0)));
}

TEST(MlpTest, BadShapesThrowClearErrors) {
  ExpectErrorContaining([] { Mlp dut(Shape(0, {4}, 2, false)); }, "input_dim must be positive");
  ExpectErrorContaining([] { Mlp dut(Shape(3, {4}, 0, false)); }, "output_dim must be positive");
  ExpectErrorContaining([] { Mlp dut(Shape(3, {4, -1}, 2, false)); }, "hidden layer 1");
  MlpShape missing = Shape(3, {4}, 2, true);
  missing.output_high.pop_back();
  ExpectErrorContaining([&] { Mlp dut(missing); }, "needs 2 lower and upper bounds, got 2 and 1");
  MlpShape inverted = Shape(3, {4}, 2, true);
  std::swap(inverted.output_low[1], inverted.output_high[1]);
  ExpectErrorContaining([&] { Mlp dut(inverted); }, "output 1 has [2.25, -1.5]");
  MlpShape stray = Shape(3, {4}, 2, false);
  stray.output_low = {0, 0};
  ExpectErrorContaining([&] { Mlp dut(stray); }, "kTanhScaled only");

  Mlp dut(Shape(3, {4}, 2, false));
  ExpectErrorContaining([&] { dut.Backward(Matrix::Zero(2, 1)); }, "needs a Forward first");
  ExpectErrorContaining([&] { dut.Forward(Matrix::Zero(4, 2)); }, "input_dim (3) rows");
  ExpectErrorContaining([&] { dut.Forward(Matrix::Zero(3, 0)); }, "got 3 × 0");
  dut.Forward(Matrix::Zero(3, 5));
  ExpectErrorContaining([&] { dut.Backward(Matrix::Zero(2, 4)); }, "dL/doutput of 2 × 5");
  ExpectErrorContaining([&] { dut.Backward(Matrix::Zero(2, 5), 4u); }, "flags");
  std::vector<float> in(2), out(2), ok_in(3);
  ExpectErrorContaining([&] { dut.Infer(in, out); }, "expects 3 inputs and 2 outputs, got 2 and 2");
  std::vector<float> wide_out(3);
  ExpectErrorContaining([&] { dut.Infer(ok_in, wide_out); }, "got 3 and 3");
  std::vector<float> flat(5);
  ExpectErrorContaining([&] { dut.SetParams(flat); }, "expects 26 values, got 5");
  Mlp other(Shape(3, {5}, 2, false));
  ExpectErrorContaining([&] { PolyakUpdate(other, 0.1f, &dut); },
                        "source has 32 parameters, target 26");
}

}  // namespace
}  // namespace cher::nn
