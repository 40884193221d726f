// The nn suite: the shapes of TD3 (DESIGN.md §6) at the batch sizes the learner uses; then this
// core's fp32 FMA and bf16 dot-product peaks (register-only loops, bench/peak_loops.h) and the
// GFLOP/s the batch-128 critic update reaches at fp32 and at bf16 against them.
#include <cstdio>
#include <cstring>
#include <optional>
#include <vector>

#include "bench/peak_loops.h"
#include "bench/suites.h"
#include "bench/timing.h"
#include "common/nn/adam.h"
#include "common/nn/kernels.h"
#include "common/nn/mlp.h"
#include "common/nn/precision.h"
#include "common/util/rng.h"

namespace cher::bench {
namespace {

// The shapes bench/torch_reference.py mirrors: state 30, action 8, critic input 30 + 8.
constexpr int kStateDim = 30;
constexpr int kActionDim = 8;

nn::MlpShape ActorShape() {
  nn::MlpShape shape;
  shape.input_dim = kStateDim;
  shape.hidden = {256, 256};
  shape.output_dim = kActionDim;
  shape.output = nn::OutputActivation::kTanhScaled;
  shape.output_low.assign(kActionDim, -1.0f);
  shape.output_high.assign(kActionDim, 1.0f);
  return shape;
}

nn::MlpShape CriticShape() {
  nn::MlpShape shape;
  shape.input_dim = kStateDim + kActionDim;
  shape.hidden = {256, 256};
  shape.output_dim = 1;
  return shape;
}

// The visual task's manager networks (h-baselines' conv model, docs/FIDELITY.md): a 32 × 32 RGB
// image through three 16-filter 5 × 5 stride-2 'same' convolutions (4 × 4 × 16 = 256 features),
// beside 129 state, context and goal inputs, then 256-256.
constexpr int kImageSide = 32;
constexpr int kImageFlat = 129;

nn::MlpShape WithImage(nn::MlpShape shape) {
  shape.conv = nn::ConvShape{
      {kImageSide, kImageSide, 3}, {{16, 5, 2}, {16, 5, 2}, {16, 5, 2}}, nn::Padding::kSame};
  shape.input_dim = kImageSide * kImageSide * 3 + kImageFlat;
  return shape;
}

nn::Matrix Filled(int rows, int cols, Rng& rng) {
  nn::Matrix m(rows, cols);
  for (int64_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.Normal());
  return m;
}

// Updates per second of zero-grad, forward, backward from a fixed dL/doutput (parameter
// gradients only, as in a TD3 update) and one Adam step, the passes at `precision`.
double UpdatesPerSecond(const nn::MlpShape& shape, int batch, const BenchOptions& options, Rng& rng,
                        nn::Precision precision = nn::Precision::kFp32) {
  nn::Mlp net(shape);
  net.Initialize(rng);
  net.SetPrecision(precision);
  nn::Adam adam(net.num_params());
  const nn::Matrix input = Filled(shape.input_dim, batch, rng);
  // dL/dq of a mean-squared loss is of the order 1/batch; the values do not change the cost
  const nn::Matrix grad_output = Filled(shape.output_dim, batch, rng) / static_cast<float>(batch);
  const double seconds = MedianSecondsPerCall(options, [&] {
    net.ZeroGrad();
    const nn::Matrix& out = net.Forward(input);
    DoNotOptimize(out.data()[0]);
    net.Backward(grad_output, nn::kParamGrads);
    adam.Step(net.grads(), net.params());
  });
  return 1.0 / seconds;
}

// The critic's update with its passes at bf16 (its peer: torch.autocast to bfloat16), where this
// CPU runs them; returns its rate.
std::optional<double> AddBf16CriticRow(const BenchOptions& options, Rng& rng,
                                       std::vector<BenchRow>* rows) {
  if (!nn::Bf16Available()) {
    std::fprintf(stderr,
                 "cher-bench nn: no bf16 products here; critic_fwd_bwd_adam_b128_bf16 "
                 "left out\n");
    return std::nullopt;
  }
  std::fprintf(stderr, "cher-bench nn: critic_fwd_bwd_adam_b128_bf16\n");
  const double rate = UpdatesPerSecond(CriticShape(), 128, options, rng, nn::Precision::kBf16);
  rows->push_back({"critic_fwd_bwd_adam_b128_bf16", rate, std::nullopt, Unit::kPerS});
  return rate;
}

// The flops of the products in one UpdatesPerSecond call of a dense `shape` at `batch`: every
// layer's forward product W·x and weight-gradient product δ·xᵀ, and every layer's input-gradient
// product Wᵀ·δ but the first's (Backward with kParamGrads computes none for the first layer),
// 2·in·out·batch each. Biases, activations, their derivatives and Adam are not counted.
double UpdateFlops(const nn::MlpShape& shape, int batch) {
  double flops = 0.0;
  int in = shape.input_dim;
  std::vector<int> outs = shape.hidden;
  outs.push_back(shape.output_dim);
  for (size_t l = 0; l < outs.size(); ++l) {
    const double product = 2.0 * in * outs[l] * batch;
    flops += (l == 0 ? 2.0 : 3.0) * product;
    in = outs[l];
  }
  return flops;
}

// The GFLOP/s of a register-only loop that runs `flops_per_round` a round.
template <typename Loop>
double PeakGflops(const BenchOptions& options, Loop loop, double flops_per_round) {
  // ~10 µs a call at a few GHz; x is read at run time, so nothing folds
  constexpr int64_t kRounds = 2048;
  volatile float x = 0.5f;
  const float seed = x;
  const double seconds = MedianSecondsPerCall(options, [&] { DoNotOptimize(loop(kRounds, seed)); });
  return kRounds * flops_per_round / seconds * 1e-9;
}

// This core's fp32 FMA peak at the width of the nn kernels in use (zmm with the AVX-512 set, ymm
// with the AVX2 one) and its bf16 dot-product peak (vdpbf16ps) where it runs bf16: rows
// `fp32_fma_peak_1core_gflop_per_s` and `bf16_dot_peak_1core_gflop_per_s`, each left out, with a
// line on stderr, where this build or CPU cannot run its loop.
struct Peaks {
  std::optional<double> fp32, bf16;
};
Peaks AddPeakRows(const BenchOptions& options, std::vector<BenchRow>* rows) {
  Peaks peaks;
  const char* kernels = nn::internal::KernelVariant();
#if CHER_BENCH_PEAK_AVX512
  if (std::strcmp(kernels, "avx512") == 0) {
    std::fprintf(stderr, "cher-bench nn: fp32_fma_peak_1core_gflop_per_s (zmm)\n");
    peaks.fp32 = PeakGflops(options, Fp32FmaLoop512, kPeakChains512 * 32.0);
  }
#endif
#if defined(__AVX2__) && defined(__FMA__)
  if (!peaks.fp32 && std::strcmp(kernels, "avx2-fma") == 0) {
    std::fprintf(stderr, "cher-bench nn: fp32_fma_peak_1core_gflop_per_s (ymm)\n");
    peaks.fp32 = PeakGflops(options, Fp32FmaLoop256, kPeakChains256 * 16.0);
  }
#endif
  if (peaks.fp32) {
    rows->push_back({"fp32_fma_peak_1core_gflop_per_s", *peaks.fp32, std::nullopt, Unit::kPerS});
  } else {
    std::fprintf(stderr,
                 "cher-bench nn: no FMA loop for the %s kernels in this build; "
                 "fp32_fma_peak_1core_gflop_per_s left out\n",
                 kernels);
  }
#if CHER_BENCH_PEAK_AVX512
  if (nn::Bf16Available()) {
    std::fprintf(stderr, "cher-bench nn: bf16_dot_peak_1core_gflop_per_s\n");
    peaks.bf16 = PeakGflops(options, Bf16DotLoop512, kPeakChains512 * 64.0);
    rows->push_back({"bf16_dot_peak_1core_gflop_per_s", *peaks.bf16, std::nullopt, Unit::kPerS});
  }
#endif
  if (!peaks.bf16) {
    std::fprintf(stderr,
                 "cher-bench nn: no bf16 dot products here; bf16_dot_peak_1core_gflop_per_s "
                 "left out\n");
  }
  return peaks;
}

}  // namespace

std::vector<BenchRow> RunNnSuite(const BenchOptions& options) {
  Rng rng(2024);
  std::vector<BenchRow> rows;

  std::fprintf(stderr, "cher-bench nn: actor_infer_b1\n");
  {
    nn::Mlp actor(ActorShape());
    actor.Initialize(rng);
    std::vector<float> state(kStateDim), action(kActionDim);
    for (float& s : state) s = static_cast<float>(rng.Normal());
    const double seconds = MedianSecondsPerCall(options, [&] {
      actor.Infer(state, action);
      DoNotOptimize(action[0]);
    });
    rows.push_back({"actor_infer_b1", seconds * 1e6, std::nullopt, Unit::kUs});
  }
  std::fprintf(stderr, "cher-bench nn: image_actor_infer_b1\n");
  {
    nn::Mlp actor(WithImage(ActorShape()));
    actor.Initialize(rng);
    std::vector<float> input(static_cast<size_t>(actor.input_dim())), action(kActionDim);
    for (float& s : input) s = static_cast<float>(rng.Uniform());
    const double seconds = MedianSecondsPerCall(options, [&] {
      actor.Infer(input, action);
      DoNotOptimize(action[0]);
    });
    rows.push_back({"image_actor_infer_b1", seconds * 1e6, std::nullopt, Unit::kUs});
  }
  std::fprintf(stderr, "cher-bench nn: image_critic_fwd_bwd_adam_b128\n");
  rows.push_back({"image_critic_fwd_bwd_adam_b128",
                  UpdatesPerSecond(WithImage(CriticShape()), 128, options, rng), std::nullopt,
                  Unit::kPerS});
  std::optional<double> critic_rate, critic_bf16_rate;  // batch 128
  for (int batch : {128, 256}) {
    const std::string suffix = "_b" + std::to_string(batch);
    std::fprintf(stderr, "cher-bench nn: critic_fwd_bwd_adam%s\n", suffix.c_str());
    const double rate = UpdatesPerSecond(CriticShape(), batch, options, rng);
    rows.push_back({"critic_fwd_bwd_adam" + suffix, rate, std::nullopt, Unit::kPerS});
    if (batch == 128) {
      critic_rate = rate;
      critic_bf16_rate = AddBf16CriticRow(options, rng, &rows);
    }
    std::fprintf(stderr, "cher-bench nn: actor_fwd_bwd_adam%s\n", suffix.c_str());
    rows.push_back({"actor_fwd_bwd_adam" + suffix,
                    UpdatesPerSecond(ActorShape(), batch, options, rng), std::nullopt,
                    Unit::kPerS});
  }

  // the products' GFLOP/s of the batch-128 critic updates above (from their rates), each beside
  // the peak of its arithmetic on this core: the ratio is the share of the peak reached
  const Peaks peaks = AddPeakRows(options, &rows);
  const double flops = UpdateFlops(CriticShape(), 128);
  rows.push_back({"critic_fwd_bwd_adam_b128_gflop_per_s", *critic_rate * flops * 1e-9, peaks.fp32,
                  Unit::kPerS});
  if (critic_bf16_rate) {
    rows.push_back({"critic_fwd_bwd_adam_b128_bf16_gflop_per_s", *critic_bf16_rate * flops * 1e-9,
                    peaks.bf16, Unit::kPerS});
  }
  return rows;
}

}  // namespace cher::bench
