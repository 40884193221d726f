// The nn suite: the shapes of TD3 (DESIGN.md §6) at the batch sizes the learner uses.
#include <cstdio>
#include <vector>

#include "bench/suites.h"
#include "bench/timing.h"
#include "common/nn/adam.h"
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
// CPU runs them.
void AddBf16CriticRow(const BenchOptions& options, Rng& rng, std::vector<BenchRow>* rows) {
  if (!nn::Bf16Available()) {
    std::fprintf(stderr,
                 "cher-bench nn: no bf16 products here; critic_fwd_bwd_adam_b128_bf16 "
                 "left out\n");
    return;
  }
  std::fprintf(stderr, "cher-bench nn: critic_fwd_bwd_adam_b128_bf16\n");
  rows->push_back({"critic_fwd_bwd_adam_b128_bf16",
                   UpdatesPerSecond(CriticShape(), 128, options, rng, nn::Precision::kBf16),
                   std::nullopt, Unit::kPerS});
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
  for (int batch : {128, 256}) {
    const std::string suffix = "_b" + std::to_string(batch);
    std::fprintf(stderr, "cher-bench nn: critic_fwd_bwd_adam%s\n", suffix.c_str());
    rows.push_back({"critic_fwd_bwd_adam" + suffix,
                    UpdatesPerSecond(CriticShape(), batch, options, rng), std::nullopt,
                    Unit::kPerS});
    if (batch == 128) AddBf16CriticRow(options, rng, &rows);
    std::fprintf(stderr, "cher-bench nn: actor_fwd_bwd_adam%s\n", suffix.c_str());
    rows.push_back({"actor_fwd_bwd_adam" + suffix,
                    UpdatesPerSecond(ActorShape(), batch, options, rng), std::nullopt,
                    Unit::kPerS});
  }
  return rows;
}

}  // namespace cher::bench
