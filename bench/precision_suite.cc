// cher-bench precision: how far the networks' products are from exact, at bf16 and at fp32, and
// what bf16 does to a critic's value on a replay batch (issue 40 item 4's numerical check).
//
// The products are the Ant worker's (bench/ant_learner.h): its critic 53→256→256→1 and its actor
// 45→256→256→8, at batch 128 and 256. The weights are an Initialize'd network's, the first
// layer's input is standard normal and each later layer's is the ReLU of the layer below's exact
// output, rounded to float; each backward product takes a standard normal dL/doutput over the
// batch, through the layer's own ReLU mask. Each product is computed by Mlp's own passes at each
// precision, on a network of that one layer (its output read through an identity output layer,
// which adds no rounding; the forward product's negative half through a second net on −W), and
// compared with Eigen double products of the same float inputs (at each precision its own ReLU
// mask). Rows `bf16_rel_err_<net>_b<B>_layer<l>_<in>x<out>_<product>_<max|rms>` (ppm): ours is
// the bf16 result's error, the reference the fp32 result's; `max` is max|c − r| / max|r| over
// the product, `rms` ‖c − r‖ / ‖r‖ (Frobenius). The output layer's products are float at bf16
// too (Mlp::SetPrecision), so its two columns agree.
//
// Then a worker critic trained for a few hundred fp32 updates on a filled replay, copied whole
// into a worker at bf16: on one sampled batch its Q(s, a) and its TD error y − Q(s, a) (y the TD3
// target of each worker's own target networks, the same target noise) at bf16 against fp32.
// Rows `bf16_vs_fp32_worker_q_b<B>_mean_abs_diff` (mean |ΔQ| over mean |Q|, ppm),
// `…_max_abs_diff` (max |ΔQ| over mean |Q|) and `bf16_vs_fp32_worker_td_error_b<B>_mean_abs_diff`
// (mean |Δδ| over mean |δ|); the absolute figures go to stderr. No timing: the suite's options
// change nothing, and it takes a few seconds.
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bench/ant_learner.h"
#include "bench/suites.h"
#include "common/nn/mlp.h"
#include "common/nn/precision.h"
#include "common/rl/td3.h"
#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::bench {
namespace {

using MatrixD = Eigen::MatrixXd;

// fp32 worker updates before the critic's Q is compared: enough to move it off its initialisation
// (its output layer starts at U(±3e-3)), a second or two
constexpr int kTrainUpdates = 300;

struct Errors {
  double max = 0.0;  // max|c − r| / max|r|
  double rms = 0.0;  // ‖c − r‖ / ‖r‖
};

Errors ErrorsOf(const nn::Matrix& result, const MatrixD& exact) {
  const MatrixD diff = result.cast<double>() - exact;
  const double scale = exact.cwiseAbs().maxCoeff();
  const double norm = exact.norm();
  return {scale > 0 ? diff.cwiseAbs().maxCoeff() / scale : 0.0,
          norm > 0 ? diff.norm() / norm : 0.0};
}

nn::Matrix Normal(int rows, int cols, Rng& rng) {
  nn::Matrix m(rows, cols);
  for (int64_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.Normal());
  return m;
}

// One dense layer's three products at one precision, and their errors against double products
// of the same float inputs.
struct LayerErrors {
  Errors forward, input_grad, weight_grad;
};

// A net of one dense layer computing W·x (in → out), read out exactly: with `hidden`, W is a
// hidden layer (ReLU, the layer `precision` applies to) behind an identity output layer, whose
// float product adds nothing (one nonzero term a sum); without, W is the output layer itself.
nn::Mlp OneLayerNet(const nn::Matrix& w, bool hidden, nn::Precision precision) {
  const int out = static_cast<int>(w.rows());
  nn::MlpShape shape;
  shape.input_dim = static_cast<int>(w.cols());
  shape.hidden = hidden ? std::vector<int>{out} : std::vector<int>{};
  shape.output_dim = out;
  nn::Mlp net(shape);
  // the layout (mlp.h): each layer's weights column-major, then its bias (zero)
  nn::Vector params = nn::Vector::Zero(net.num_params());
  Eigen::Map<nn::Matrix>(params.data(), out, shape.input_dim) = w;
  if (hidden) {
    const int64_t second = int64_t{out} * shape.input_dim + out;
    Eigen::Map<nn::Matrix>(params.data() + second, out, out).setIdentity();
  }
  net.SetParams(std::span<const float>(params.data(), static_cast<size_t>(params.size())));
  net.SetPrecision(precision);
  return net;
}

LayerErrors MeasureLayer(const nn::Matrix& w, const nn::Matrix& x, const nn::Matrix& grad_out,
                         bool hidden, nn::Precision precision) {
  const int out = static_cast<int>(w.rows());
  const int in = static_cast<int>(w.cols());
  nn::Mlp net = OneLayerNet(w, hidden, precision);
  nn::Matrix z = net.Forward(x);
  nn::Matrix mask = nn::Matrix::Ones(out, x.cols());
  if (hidden) {
    // relu(W·x) − relu(−W·x) = W·x: rounding to bf16 and summing are symmetric in sign, so the
    // second net's products are the first's negated, bit for bit (checked where both are > 0)
    nn::Mlp negated = OneLayerNet(-w, hidden, precision);
    const nn::Matrix& negative = negated.Forward(x);
    for (int64_t i = 0; i < z.size(); ++i) {
      CHER_THROW_UNLESS(z.data()[i] == 0.0f || negative.data()[i] == 0.0f,
                        "cher-bench precision: W·x and (−W)·x disagree in sign");
      mask.data()[i] = z.data()[i] > 0.0f ? 1.0f : 0.0f;
    }
    z -= negative;
  }
  net.ZeroGrad();
  const nn::Matrix input_grad = net.Backward(grad_out, nn::kParamGrads | nn::kInputGrads);
  const nn::Matrix weight_grad = Eigen::Map<const nn::Matrix>(net.grads().data(), out, in);

  const MatrixD wd = w.cast<double>();
  const MatrixD xd = x.cast<double>();
  // dL/dz: dL/doutput through this precision's own ReLU mask (exact in float, and so in double)
  const MatrixD delta = grad_out.cwiseProduct(mask).cast<double>();
  return {ErrorsOf(z, wd * xd), ErrorsOf(input_grad, wd.transpose() * delta),
          ErrorsOf(weight_grad, delta * xd.transpose())};
}

// Every layer's products of `shape` at `batch`, at bf16 (ours) and fp32 (the reference).
void AddNetRows(const std::string& net_name, const nn::MlpShape& shape, int batch, Rng& rng,
                std::vector<BenchRow>* rows) {
  nn::MlpShape dense = shape;
  dense.output = nn::OutputActivation::kLinear;  // the products are the same; no bounds needed
  dense.output_low.clear();
  dense.output_high.clear();
  nn::Mlp init(dense);
  init.Initialize(rng);
  std::vector<int> outs = shape.hidden;
  outs.push_back(shape.output_dim);
  nn::Matrix x = Normal(shape.input_dim, batch, rng);
  int64_t offset = 0;
  int in = shape.input_dim;
  for (size_t l = 0; l < outs.size(); ++l) {
    const int out = outs[l];
    const nn::Matrix w = Eigen::Map<const nn::Matrix>(init.params().data() + offset, out, in);
    offset += int64_t{out} * in + out;
    const bool hidden = l + 1 < outs.size();
    const nn::Matrix grad_out = Normal(out, batch, rng);
    const LayerErrors bf16 = MeasureLayer(w, x, grad_out, hidden, nn::Precision::kBf16);
    const LayerErrors fp32 = MeasureLayer(w, x, grad_out, hidden, nn::Precision::kFp32);
    std::string name = "bf16_rel_err_" + net_name;
    name += "_b" + std::to_string(batch) + "_layer" + std::to_string(l) + "_";
    name += std::to_string(in) + "x" + std::to_string(out) + "_";
    const auto add = [&](const char* product, const Errors& ours, const Errors& reference) {
      rows->push_back({name + product + "_max", 1e6 * ours.max, 1e6 * reference.max, Unit::kPpm});
      rows->push_back({name + product + "_rms", 1e6 * ours.rms, 1e6 * reference.rms, Unit::kPpm});
    };
    add("fwd", bf16.forward, fp32.forward);
    add("input_grad", bf16.input_grad, fp32.input_grad);
    add("weight_grad", bf16.weight_grad, fp32.weight_grad);
    // the next layer's input: this one's exact output through its ReLU, in float
    if (hidden) x = (w.cast<double>() * x.cast<double>()).cwiseMax(0.0).cast<float>();
    in = out;
  }
}

void CopyNet(nn::Mlp& from, nn::Mlp* to) {
  to->SetParams(
      std::span<const float>(from.params().data(), static_cast<size_t>(from.num_params())));
}

// The trained worker's critic 1 at bf16 against fp32 on one sampled batch of `batch`.
void AddCriticRows(rl::LearnerCore& core, rl::Td3& bf16, int batch, std::vector<BenchRow>* rows) {
  rl::Td3& fp32 = core.worker();
  rl::WorkerBatch wb;
  core.replay().SampleWorker(batch, core.rng(), &wb);
  nn::Matrix critic_in(wb.state.rows() + wb.action.rows(), batch);
  critic_in << wb.state, wb.action;
  const nn::Matrix q32 = fp32.critic1().Forward(critic_in);
  const nn::Matrix q16 = bf16.critic1().Forward(critic_in);
  // the same target noise for both: generators in the same state
  Rng noise32(7), noise16(7);
  const nn::Matrix td32 = fp32.TargetValues(wb.reward, wb.next_state, wb.not_done, noise32) - q32;
  const nn::Matrix td16 = bf16.TargetValues(wb.reward, wb.next_state, wb.not_done, noise16) - q16;
  const double mean_q = q32.cwiseAbs().cast<double>().mean();
  const double mean_dq = (q16 - q32).cwiseAbs().cast<double>().mean();
  const double max_dq = (q16 - q32).cwiseAbs().maxCoeff();
  const double mean_td = td32.cwiseAbs().cast<double>().mean();
  const double mean_dtd = (td16 - td32).cwiseAbs().cast<double>().mean();
  std::fprintf(stderr,
               "cher-bench precision: worker critic at batch %d: mean |Q| %.6g, mean |ΔQ| %.3g, "
               "max |ΔQ| %.3g; mean |TD error| %.6g, mean |Δ TD error| %.3g\n",
               batch, mean_q, mean_dq, max_dq, mean_td, mean_dtd);
  const std::string b = "_b" + std::to_string(batch);
  rows->push_back({"bf16_vs_fp32_worker_q" + b + "_mean_abs_diff", 1e6 * mean_dq / mean_q,
                   std::nullopt, Unit::kPpm});
  rows->push_back({"bf16_vs_fp32_worker_q" + b + "_max_abs_diff", 1e6 * max_dq / mean_q,
                   std::nullopt, Unit::kPpm});
  rows->push_back({"bf16_vs_fp32_worker_td_error" + b + "_mean_abs_diff", 1e6 * mean_dtd / mean_td,
                   std::nullopt, Unit::kPpm});
}

}  // namespace

std::vector<BenchRow> RunPrecisionSuite(const BenchOptions&) {
  std::vector<BenchRow> rows;
  if (!nn::Bf16Available()) {
    std::fprintf(stderr, "cher-bench precision: no bf16 products here; every row is left out\n");
    return rows;
  }
  const std::unique_ptr<rl::LearnerCore> core = FilledCore(nn::Precision::kFp32);
  rl::Td3& worker = core->worker();
  Rng rng(40);
  for (const int batch : {128, 256}) {
    std::fprintf(stderr, "cher-bench precision: the worker critic's and actor's products, b%d\n",
                 batch);
    AddNetRows("critic", worker.critic1().shape(), batch, rng, &rows);
    AddNetRows("actor", worker.actor().shape(), batch, rng, &rows);
  }

  std::fprintf(stderr, "cher-bench precision: %d fp32 worker updates, then Q at bf16 and fp32\n",
               kTrainUpdates);
  rl::WorkerBatch wb;
  for (int i = 0; i < kTrainUpdates; ++i) WorkerUpdate(*core, &wb);
  rl::Td3Config config = worker.config();
  config.precision = nn::Precision::kBf16;
  Rng init(1);
  rl::Td3 bf16("worker", worker.state_dim(), worker.action_low(), worker.action_high(), config,
               init);
  CopyNet(worker.actor(), &bf16.actor());
  CopyNet(worker.critic1(), &bf16.critic1());
  CopyNet(worker.critic2(), &bf16.critic2());
  CopyNet(worker.actor_target(), &bf16.actor_target());
  CopyNet(worker.critic1_target(), &bf16.critic1_target());
  CopyNet(worker.critic2_target(), &bf16.critic2_target());
  for (const int batch : {128, 256}) AddCriticRows(*core, bf16, batch, &rows);
  return rows;
}

}  // namespace cher::bench
