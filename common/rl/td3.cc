#include "common/rl/td3.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "common/nn/pipeline.h"
#include "common/nn/threads.h"
#include "common/util/check.h"

namespace cher::rl {
namespace {

nn::MlpShape ActorShape(int state_dim, const std::vector<float>& low,
                        const std::vector<float>& high, const std::vector<int>& hidden,
                        const std::optional<nn::ConvShape>& conv) {
  nn::MlpShape shape;
  shape.conv = conv;
  shape.input_dim = state_dim;
  shape.hidden = hidden;
  shape.output_dim = static_cast<int>(low.size());
  shape.output = nn::OutputActivation::kTanhScaled;
  shape.output_low = low;
  shape.output_high = high;
  return shape;
}

nn::MlpShape CriticShape(int state_dim, int action_dim, const std::vector<int>& hidden,
                         const std::optional<nn::ConvShape>& conv) {
  nn::MlpShape shape;
  shape.conv = conv;
  shape.input_dim = state_dim + action_dim;
  shape.hidden = hidden;
  shape.output_dim = 1;
  shape.output = nn::OutputActivation::kLinear;
  return shape;
}

// The side-by-side task (nn::RunSideBySide's index) that owns critic 1: it updates critic 1 and
// its target and, in the actor step, runs critic 1's pieces. Task 1 runs on the pool's thread
// while the caller takes task 0 and, with it, the update's serial work (sampling, target noise)
// and the actor. Each net kept on one thread keeps its weights in one core's cache: a net read
// or written on both cores takes its lines back and forth (see cher-bench's
// shared_params_rewrite row). Each task owns its nets and buffers: the bits are the same
// whichever thread runs it.
constexpr int kCritic1Task = 1;

// Which critic (0: critic 1) side-by-side task t updates.
int CriticOfTask(int t) { return t == kCritic1Task ? 0 : 1; }

// Columns of one piece of the pipelined actor step: two cache lines of critic 1's one-row output
// and gradient, so no line is written by both threads; four pieces at batch 128, enough for the
// pipeline's ends to cost little.
constexpr int kActorPieceCols = 32;

nn::Mlp Initialized(const nn::MlpShape& shape, Rng& rng) {
  nn::Mlp net(shape);
  net.Initialize(rng);
  return net;
}

}  // namespace

Td3::Td3(const std::string& name, int state_dim, std::vector<float> action_low,
         std::vector<float> action_high, const Td3Config& config, Rng& init_rng,
         const std::optional<nn::ConvShape>& conv)
    : name_(name),
      state_dim_(state_dim),
      low_(std::move(action_low)),
      high_(std::move(action_high)),
      config_(config),
      actor_(Initialized(ActorShape(state_dim, low_, high_, config.hidden, conv), init_rng)),
      critic1_(Initialized(
          CriticShape(state_dim, static_cast<int>(low_.size()), config.hidden, conv), init_rng)),
      critic2_(Initialized(
          CriticShape(state_dim, static_cast<int>(low_.size()), config.hidden, conv), init_rng)),
      actor_target_(actor_),
      critic1_target_(critic1_),
      critic2_target_(critic2_),
      actor_opt_(actor_.num_params(), {config.actor_lr}),
      critic1_opt_(critic1_.num_params(), {config.critic_lr}),
      critic2_opt_(critic2_.num_params(), {config.critic_lr}) {
  for (nn::Mlp* net :
       {&actor_, &critic1_, &critic2_, &actor_target_, &critic1_target_, &critic2_target_}) {
    net->SetPrecision(config.precision);
  }
}

void Td3::Concat(const nn::Matrix& top, const nn::Matrix& bottom, nn::Matrix* out) const {
  out->resize(top.rows() + bottom.rows(), top.cols());
  out->topRows(top.rows()) = top;
  out->bottomRows(bottom.rows()) = bottom;
}

void Td3::TargetActions(const nn::Matrix& next_state, Rng& rng) {
  const int batch = static_cast<int>(next_state.cols());
  next_action_ = actor_target_.Forward(next_state);
  // target policy smoothing: clipped Gaussian noise scaled by each dimension's half-range
  for (int j = 0; j < batch; ++j) {
    for (int i = 0; i < action_dim(); ++i) {
      const float half = 0.5f * (high_[i] - low_[i]);
      const float clip = config_.target_noise_clip * half;
      const float noise =
          std::clamp(static_cast<float>(rng.Normal()) * config_.target_noise * half, -clip, clip);
      next_action_(i, j) = std::clamp(next_action_(i, j) + noise, low_[i], high_[i]);
    }
  }
  Concat(next_state, next_action_, &next_critic_in_);
}

void Td3::TargetFromTwins(const nn::Matrix& reward, const nn::Matrix& not_done) {
  target_ = critic1_target_.output().cwiseMin(critic2_target_.output());
  target_ = reward + config_.gamma * not_done.cwiseProduct(target_);
}

const nn::Matrix& Td3::TargetValues(const nn::Matrix& reward, const nn::Matrix& next_state,
                                    const nn::Matrix& not_done, Rng& rng) {
  TargetActions(next_state, rng);
  critic1_target_.Forward(next_critic_in_);
  critic2_target_.Forward(next_critic_in_);
  TargetFromTwins(reward, not_done);
  return target_;
}

CriticStats Td3::UpdateCritics(const nn::Matrix& state, const nn::Matrix& action,
                               const nn::Matrix& reward, const nn::Matrix& next_state,
                               const nn::Matrix& not_done, Rng& rng) {
  const StepClock clock(this, /*starts_update=*/true);
  const int batch = static_cast<int>(state.cols());
  Concat(state, action, &critic_in_);
  const bool owned = schedule_ == UpdateSchedule::kOwned;
  if (owned) {
    OwnedValues(next_state, rng);
  } else {
    // the target actions' products split across the threads, then the twin targets side by side
    TargetActions(next_state, rng);
    auto target = [&](int t) {
      (CriticOfTask(t) == 0 ? critic1_target_ : critic2_target_).Forward(next_critic_in_);
    };
    nn::RunSideBySide(2, target);
  }
  TargetFromTwins(reward, not_done);

  const float d = config_.huber_delta;
  // the twin critics' steps side by side: each owns its net, optimizer and gradient buffer, so
  // either thread computes the same bits
  double loss[2] = {0.0, 0.0};
  float q_mean = 0.f;
  auto update = [&](int task) {
    const int t = CriticOfTask(task);
    nn::Mlp& net = t == 0 ? critic1_ : critic2_;
    nn::Matrix& grad_q = critic_grad_q_[t];
    const nn::Matrix& q = owned ? net.output() : net.Forward(critic_in_);
    grad_q.resize(1, batch);
    for (int j = 0; j < batch; ++j) {
      const float x = q(0, j) - target_(0, j);
      loss[t] += Huber(x, d);
      grad_q(0, j) = HuberGrad(x, d) / static_cast<float>(batch);
    }
    if (t == 0) q_mean = q.mean();
    net.ZeroGrad();
    net.Backward(grad_q, nn::kParamGrads);
    CheckFinite(net, t == 0 ? "critic 1" : "critic 2");
    (t == 0 ? critic1_opt_ : critic2_opt_).Step(net.grads(), net.params());
  };
  nn::RunSideBySide(2, update);
  CriticStats stats;
  stats.q_mean = q_mean;
  stats.loss += loss[0] / batch;
  stats.loss += loss[1] / batch;
  return stats;
}

void Td3::OwnedValues(const nn::Matrix& next_state, Rng& rng) {
  // Every net on the thread that owns it (kCritic1Task): the target actor and critic 2's nets
  // on the caller, critic 1's beside them; critic 1's value of the batch while the target
  // actions are drawn, its target after them. Each net whole on one thread: the same bits as
  // one after another.
  auto target_actions = [&](int) { TargetActions(next_state, rng); };
  auto value1 = [&](int) { critic1_.Forward(critic_in_); };
  auto target1 = [&](int) { critic1_target_.Forward(next_critic_in_); };
  auto target2 = [&](int) { critic2_target_.Forward(next_critic_in_); };
  auto value2 = [&](int) { critic2_.Forward(critic_in_); };
  constexpr int kCaller = 1 - kCritic1Task;
  const nn::PipelineStage values[] = {
      nn::Stage(kCaller, target_actions, nn::kAfterNothing),
      nn::Stage(kCritic1Task, value1, nn::kAfterNothing), nn::Stage(kCritic1Task, target1, 0),
      nn::Stage(kCaller, target2, 0), nn::Stage(kCaller, value2, nn::kAfterNothing)};
  nn::RunPipeline(values, 1);
}

double Td3::UpdateActor(const nn::Matrix& state) {
  const StepClock clock(this, /*starts_update=*/false);
  const int batch = static_cast<int>(state.cols());
  if (schedule_ == UpdateSchedule::kOwned && !actor_.shape().conv && batch >= 2 * kActorPieceCols) {
    return UpdateActorPipelined(state);
  }
  const nn::Matrix& action = actor_.Forward(state);
  Concat(state, action, &critic_in_);
  const double loss = -critic1_.Forward(critic_in_).mean();
  grad_q_.setConstant(1, batch, -1.0f / static_cast<float>(batch));
  const nn::Matrix& grad_in = critic1_.Backward(grad_q_, nn::kInputGrads);
  StepActor(grad_in.bottomRows(action_dim()));
  return loss;
}

double Td3::UpdateActorPipelined(const nn::Matrix& state) {
  // The step's chain (actor forward, critic 1 forward and input gradient, actor backward) by
  // pieces of the batch: the actor's stages on the caller, critic 1's on its own task, piece p of
  // one beside piece p ± 1 of the other. Each column is the same bits as in the whole passes,
  // and the actor's gradient adds its pieces in column order, so the step is the one above.
  CHER_THROW_UNLESS(state.rows() == state_dim_, "the ", name_, " actor step expects states of ",
                    state_dim_, " rows, got ", state.rows());
  const int batch = static_cast<int>(state.cols());
  const int pieces = (batch + kActorPieceCols - 1) / kActorPieceCols;
  const int a = action_dim();
  actor_.BeginForward(batch);
  critic1_.BeginForward(batch);
  critic_in_.resize(state_dim_ + a, batch);
  grad_q_.setConstant(1, batch, -1.0f / static_cast<float>(batch));
  const auto first = [](int p) { return p * kActorPieceCols; };
  const auto cols = [batch](int p) {
    return std::min(kActorPieceCols, batch - p * kActorPieceCols);
  };
  auto act = [&](int p) {
    actor_.ForwardColumns(state, first(p), cols(p));
    critic_in_.topRows(state_dim_).middleCols(first(p), cols(p)) =
        state.middleCols(first(p), cols(p));
    critic_in_.bottomRows(a).middleCols(first(p), cols(p)) =
        actor_.output().middleCols(first(p), cols(p));
  };
  const nn::Matrix* grad_in = nullptr;
  auto criticize = [&](int p) {
    critic1_.ForwardColumns(critic_in_, first(p), cols(p));
    grad_in = &critic1_.BackwardColumns(grad_q_, first(p), cols(p), nn::kInputGrads);
  };
  auto learn = [&](int p) {
    if (p == 0) actor_.ZeroGrad();
    actor_.BackwardColumns(grad_in->bottomRows(a), first(p), cols(p), nn::kParamGrads);
    // Adam on this thread too, where the actor's weights are
    if (p == pieces - 1) ApplyActorGrads();
  };
  const nn::PipelineStage stages[] = {nn::Stage(1 - kCritic1Task, act),
                                      nn::Stage(kCritic1Task, criticize),
                                      nn::Stage(1 - kCritic1Task, learn)};
  nn::RunPipeline(stages, pieces);
  actor_on_caller_ = true;
  return -critic1_.output().mean();
}

void Td3::StepActor(const nn::Matrix& grad_action) {
  actor_.ZeroGrad();
  actor_.Backward(grad_action, nn::kParamGrads);
  ApplyActorGrads();
}

void Td3::ApplyActorGrads() {
  actor_on_caller_ = false;  // outside the pipeline, Adam splits the actor across the threads
  CheckFinite(actor_, "actor");
  actor_opt_.Step(actor_.grads(), actor_.params());
}

void Td3::UpdateTargets() {
  const StepClock clock(this, /*starts_update=*/false);
  // each critic on the thread that updated it, where its parameters are in cache; the actor
  // where its last Adam step ran: beside critic 2 on the caller after a pipelined actor step,
  // else split across the threads as Adam split it
  auto polyak = [&](int t) {
    if (CriticOfTask(t) == 0) {
      nn::PolyakUpdate(critic1_, config_.tau, &critic1_target_);
    } else {
      nn::PolyakUpdate(critic2_, config_.tau, &critic2_target_);
      if (actor_on_caller_) nn::PolyakUpdate(actor_, config_.tau, &actor_target_);
    }
  };
  nn::RunSideBySide(2, polyak);
  if (!actor_on_caller_) nn::PolyakUpdate(actor_, config_.tau, &actor_target_);
}

Td3::StepClock::StepClock(Td3* td3, bool starts_update)
    : td3_(td3), start_(std::chrono::steady_clock::now()) {
  if (starts_update) {
    // the update before this one is over: its time goes to the schedule it ran under
    if (td3_->update_seconds_ > 0) td3_->tuner_.Record(td3_->update_seconds_);
    td3_->update_seconds_ = 0;
    if (nn::Threads() < 2) {
      td3_->schedule_ = UpdateSchedule::kSplit;  // one thread: nothing is split, nothing to time
    } else {
      td3_->schedule_ = td3_->forced_schedule_.value_or(td3_->tuner_.current());
    }
  }
  if (td3_->schedule_ == UpdateSchedule::kOneThread) one_thread_.emplace();
}

Td3::StepClock::~StepClock() {
  if (nn::Threads() < 2 || td3_->forced_schedule_) return;
  td3_->update_seconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Td3::CheckFinite(const nn::Mlp& net, const char* which) const {
  CHER_THROW_UNLESS(nn::AllFinite(net.grads()), "the ", name_, " ", which,
                    " gradient is not finite: the loss diverged; the update was stopped before "
                    "writing non-finite weights");
}

void SaveNet(const nn::Mlp& net, BinaryWriter& out) {
  out.WriteArray(net.params().data(), net.num_params());
}

void LoadNet(nn::Mlp* net, BinaryReader& in) {
  in.ReadArrayInto(net->params().data(), net->num_params());
}

void SaveAdam(const nn::Adam& opt, BinaryWriter& out) {
  out.Write(opt.step_count());
  out.WriteArray(opt.first_moment().data(), opt.first_moment().size());
  out.WriteArray(opt.second_moment().data(), opt.second_moment().size());
}

void LoadAdam(nn::Adam* opt, BinaryReader& in) {
  const auto steps = in.Read<int64_t>();
  nn::Vector m(opt->first_moment().size()), v(opt->second_moment().size());
  in.ReadArrayInto(m.data(), m.size());
  in.ReadArrayInto(v.data(), v.size());
  opt->set_state(m, v, steps);
}

void Td3::Save(BinaryWriter& out) const {
  out.WriteTag(name_.c_str());
  for (const nn::Mlp* net :
       {&actor_, &critic1_, &critic2_, &actor_target_, &critic1_target_, &critic2_target_}) {
    SaveNet(*net, out);
  }
  for (const nn::Adam* opt : {&actor_opt_, &critic1_opt_, &critic2_opt_}) SaveAdam(*opt, out);
}

void Td3::Load(BinaryReader& in) {
  in.ExpectTag(name_.c_str());
  for (nn::Mlp* net :
       {&actor_, &critic1_, &critic2_, &actor_target_, &critic1_target_, &critic2_target_}) {
    LoadNet(net, in);
  }
  for (nn::Adam* opt : {&actor_opt_, &critic1_opt_, &critic2_opt_}) LoadAdam(opt, in);
}

}  // namespace cher::rl
