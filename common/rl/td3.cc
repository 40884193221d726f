#include "common/rl/td3.h"

#include <algorithm>
#include <cmath>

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

// Which critic (0: critic 1) side-by-side task t updates. Critic 1 goes to task 1, which runs on
// the pool's thread while the caller takes task 0: the actor step reads critic 1 split across
// both threads, so its next Adam step and Polyak average cost more than critic 2's (the other
// core's copies of its lines are taken back), and the caller already does the update's serial
// work (sampling, target noise). Each task owns its critic's nets and buffers: the bits are the
// same whichever thread runs it.
int CriticOfTask(int t) { return 1 - t; }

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
      critic2_opt_(critic2_.num_params(), {config.critic_lr}) {}

void Td3::Concat(const nn::Matrix& top, const nn::Matrix& bottom, nn::Matrix* out) const {
  out->resize(top.rows() + bottom.rows(), top.cols());
  out->topRows(top.rows()) = top;
  out->bottomRows(bottom.rows()) = bottom;
}

const nn::Matrix& Td3::TargetValues(const nn::Matrix& reward, const nn::Matrix& next_state,
                                    const nn::Matrix& not_done, Rng& rng) {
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
  Concat(next_state, next_action_, &critic_in_);
  // the twin targets side by side, each net's buffers its own
  const nn::Matrix* q[2] = {nullptr, nullptr};
  auto forward = [&](int t) {
    const int c = CriticOfTask(t);
    q[c] = &(c == 0 ? critic1_target_ : critic2_target_).Forward(critic_in_);
  };
  nn::RunSideBySide(2, forward);
  target_ = q[0]->cwiseMin(*q[1]);
  target_ = reward + config_.gamma * not_done.cwiseProduct(target_);
  return target_;
}

CriticStats Td3::UpdateCritics(const nn::Matrix& state, const nn::Matrix& action,
                               const nn::Matrix& reward, const nn::Matrix& next_state,
                               const nn::Matrix& not_done, Rng& rng) {
  const int batch = static_cast<int>(state.cols());
  TargetValues(reward, next_state, not_done, rng);
  Concat(state, action, &critic_in_);
  const float d = config_.huber_delta;
  // the twin critics side by side: each owns its net, optimizer and gradient buffer, so either
  // thread computes the same bits
  double loss[2] = {0.0, 0.0};
  float q_mean = 0.f;
  auto update = [&](int task) {
    const int t = CriticOfTask(task);
    nn::Mlp& net = t == 0 ? critic1_ : critic2_;
    nn::Matrix& grad_q = critic_grad_q_[t];
    const nn::Matrix& q = net.Forward(critic_in_);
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

double Td3::UpdateActor(const nn::Matrix& state) {
  const int batch = static_cast<int>(state.cols());
  const nn::Matrix& action = actor_.Forward(state);
  Concat(state, action, &critic_in_);
  const double loss = -critic1_.Forward(critic_in_).mean();
  grad_q_.setConstant(1, batch, -1.0f / static_cast<float>(batch));
  const nn::Matrix& grad_in = critic1_.Backward(grad_q_, nn::kInputGrads);
  StepActor(grad_in.bottomRows(action_dim()));
  return loss;
}

void Td3::StepActor(const nn::Matrix& grad_action) {
  actor_.ZeroGrad();
  actor_.Backward(grad_action, nn::kParamGrads);
  ApplyActorGrads();
}

void Td3::ApplyActorGrads() {
  CheckFinite(actor_, "actor");
  actor_opt_.Step(actor_.grads(), actor_.params());
}

void Td3::UpdateTargets() {
  // each critic on the thread that updated it, where its parameters are in cache; then the actor,
  // which Adam updated in halves on both threads, split the same way
  auto polyak = [&](int t) {
    if (CriticOfTask(t) == 0) {
      nn::PolyakUpdate(critic1_, config_.tau, &critic1_target_);
    } else {
      nn::PolyakUpdate(critic2_, config_.tau, &critic2_target_);
    }
  };
  nn::RunSideBySide(2, polyak);
  nn::PolyakUpdate(actor_, config_.tau, &actor_target_);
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
