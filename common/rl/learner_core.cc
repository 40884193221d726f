#include "common/rl/learner_core.h"

#include <cmath>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>

#include "common/rl/hac.h"
#include "common/rl/manager_input.h"

#include "common/rl/checkpoint_file.h"
#include "common/rl/policy_file.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"

namespace cher::rl {
namespace {

constexpr const char* kCheckpointMagic = "cher-learner-checkpoint-v2";

std::vector<float> ToFloats(const std::vector<double>& values) {
  return std::vector<float>(values.begin(), values.end());
}

GoalSpace GoalsOrEmpty(const TaskSpec& task) { return task.goals; }

// HIRO's σ of the stored actions: the actors' exploration noise times each half-range.
std::vector<float> ActionSigma(const TaskSpec& task, double noise) {
  std::vector<float> sigma(task.action_low.size());
  for (size_t i = 0; i < sigma.size(); ++i) {
    sigma[i] = static_cast<float>(noise * 0.5 * (task.action_high[i] - task.action_low[i]));
  }
  return sigma;
}

}  // namespace

TaskSpec TaskFromSpec(const envs::EnvSpec& spec, Algo algo) {
  TaskSpec task;
  task.shape.obs_dim = spec.obs_dim;
  task.shape.context_dim = spec.context_dim;
  task.shape.action_dim = spec.action_dim();
  task.action_low = ToFloats(spec.action_low);
  task.action_high = ToFloats(spec.action_high);
  if (algo != Algo::kTd3) {
    task.goals = GoalSpace::FromSpec(spec);
    task.shape.goal_dim = task.goals.dim();
  }
  CHER_THROW_UNLESS(spec.image_height >= 0 && spec.image_width >= 0 &&
                        (spec.image_height > 0) == (spec.image_width > 0),
                    "task ", spec.name, " has a ", spec.image_height, " x ", spec.image_width,
                    " image, expected both sizes positive or both 0");
  if (spec.image_bytes() > 0) {
    task.image = {spec.image_height, spec.image_width, envs::EnvSpec::kImageChannels};
  }
  for (const int index : spec.manager_hidden_obs) {
    CHER_THROW_UNLESS(index >= 0 && index < spec.obs_dim, "task ", spec.name, " hides observation ",
                      index, " from the manager, expected 0..", spec.obs_dim - 1);
  }
  task.manager_hidden_obs = spec.manager_hidden_obs;
  return task;
}

LearnerCore::LearnerCore(const RlConfig& config, const TaskSpec& task)
    : config_(config),
      task_(task),
      rng_(config.seed, /*stream=*/0x1ea4e4),
      replay_(task.shape, GoalsOrEmpty(task), config.meta_period, config.buffer_transitions,
              config.reward_scale,
              {config.worker_bootstraps_at_termination, config.worker_samples_period_end},
              static_cast<int>(task.image.size())),
      worker_("worker",
              task.shape.obs_dim +
                  (config.hierarchical() ? task.shape.goal_dim : task.shape.context_dim),
              task.action_low, task.action_high, config.worker, rng_),
      log_lambda_(nn::Vector::Constant(1, static_cast<float>(config.lambda_log_init))),
      lambda_opt_(1, {config.lambda_lr}) {
  config_.Validate();
  if (config_.hierarchical()) {
    CHER_THROW_UNLESS(task.shape.goal_dim > 0, AlgoName(config.algo),
                      " needs a goal space; the task has none");
    // HAC's hindsight batch copies states column by column and knows nothing of frames
    CHER_THROW_UNLESS(task.image.size() == 0 || config.algo != Algo::kHac,
                      "hac is not built for tasks whose manager sees a frame");
    manager_.emplace("manager", ManagerStateDim(task), task.goals.low(), task.goals.high(),
                     config.manager, rng_, ManagerConv(task));
  } else {
    CHER_THROW_UNLESS(task.image.size() == 0,
                      "flat td3 is not built for tasks whose observation has a frame");
    CHER_THROW_UNLESS(task.shape.goal_dim == 0, "flat td3 takes no goals; the task has ",
                      task.shape.goal_dim);
  }
  if (config_.algo == Algo::kHiro) {
    hiro_.emplace(task.shape, task.goals, config.meta_period, config.hiro_candidates,
                  ActionSigma(task, config.hiro_action_noise));
  }
  if (!config_.transfer_worker.empty()) {
    if (IsPolicyFile(config_.transfer_worker)) {
      const PolicyFile policy = ReadPolicyFile(config_.transfer_worker);
      CHER_THROW_UNLESS(!policy.worker.empty(), config_.transfer_worker,
                        " keeps no goal-conditioned worker: it was written by ", policy.algo);
      LoadTransferWorkerFromPolicy(policy.worker);
    } else {
      const CheckpointFile file = CheckpointFile::Read(config_.transfer_worker);
      ViewStream in(file.core());
      LoadTransferWorker(in);
    }
  }
  metrics_.lambda = lambda();
}

void LearnerCore::LoadTransferWorker(std::istream& in_stream) {
  CHER_THROW_UNLESS(config_.hierarchical(),
                    "a transferred worker needs a hierarchical algorithm, "
                    "this learner runs ",
                    AlgoName(config_.algo));
  BinaryReader in(&in_stream);
  in.ExpectTag(kCheckpointMagic);
  const std::string algo = in.ReadString();
  CHER_THROW_UNLESS(ParseAlgo(algo) != Algo::kTd3,
                    "a transfer checkpoint needs a goal-conditioned worker; it was written by td3");
  const auto shape = in.Read<TaskShape>();
  const TaskShape& mine = task_.shape;
  CHER_THROW_UNLESS(shape.obs_dim == mine.obs_dim && shape.goal_dim == mine.goal_dim &&
                        shape.action_dim == mine.action_dim,
                    "transfer checkpoint's worker has observation ", shape.obs_dim, ", goal ",
                    shape.goal_dim, " and action ", shape.action_dim,
                    " sizes; this task's worker has observation ", mine.obs_dim, ", goal ",
                    mine.goal_dim, " and action ", mine.action_dim);
  // skip what precedes the worker in Save's layout: RNG, metrics, λ and its optimizer
  in.Read<Rng::State>();
  in.Read<LearnerMetrics>();
  in.Read<int64_t>();
  float log_lambda = 0.f;
  in.ReadArrayInto(&log_lambda, 1);
  nn::Adam skipped(1, {config_.lambda_lr});
  LoadAdam(&skipped, in);
  worker_.Load(in);
  worker_frozen_ = true;
}

std::string LearnerCore::SaveWorkerForTransfer() const {
  if (!config_.hierarchical()) return "";
  std::ostringstream bytes;
  BinaryWriter out(&bytes);
  for (const nn::Mlp* net : {&worker_.actor(), &worker_.critic1(), &worker_.critic2()}) {
    SaveNet(*net, out);
  }
  out.Check();
  return bytes.str();
}

void LearnerCore::LoadTransferWorkerFromPolicy(std::string_view worker_section) {
  CHER_THROW_UNLESS(config_.hierarchical(),
                    "a transferred worker needs a hierarchical algorithm, this learner runs ",
                    AlgoName(config_.algo));
  ViewStream bytes(worker_section);
  BinaryReader in(&bytes);
  const std::pair<const char*, nn::Mlp*> nets[] = {{"actor", &worker_.actor()},
                                                   {"critic 1", &worker_.critic1()},
                                                   {"critic 2", &worker_.critic2()}};
  for (const auto& [name, net] : nets) {
    const std::streampos at = bytes.tellg();
    const auto count = in.Read<int64_t>();
    CHER_THROW_UNLESS(count == net->num_params(), "the transferred worker's ", name, " has ", count,
                      " parameters, this task's worker ", name, " ", net->num_params(),
                      ": their observation, goal or action sizes differ");
    bytes.seekg(at);
    LoadNet(net, in);
  }
  worker_.actor_target().params() = worker_.actor().params();
  worker_.critic1_target().params() = worker_.critic1().params();
  worker_.critic2_target().params() = worker_.critic2().params();
  worker_frozen_ = true;
}

double LearnerCore::lambda() const {
  if (config_.algo != Algo::kCher) return 0.0;
  if (!config_.delta) return config_.lambda;
  return std::exp(static_cast<double>(log_lambda_[0]));
}

IngestStatus LearnerCore::Ingest(const TransitionChunk& chunk) {
  const IngestStatus status = replay_.Ingest(chunk);
  if (status == IngestStatus::kAccepted) metrics_.steps += chunk.num_steps;
  return status;
}

int64_t LearnerCore::RunDueUpdates() {
  if (learning_started_at_ < 0) {
    if (replay_.size_transitions() < std::max<int64_t>(config_.learning_starts, 1)) return 0;
    learning_started_at_ = metrics_.steps;
  }
  const auto owed = static_cast<int64_t>(std::floor(
      static_cast<double>(metrics_.steps - learning_started_at_) * config_.updates_per_step));
  int64_t done = 0;
  while (metrics_.updates_worker < owed) {
    UpdateOnce();
    ++done;
  }
  return done;
}

void LearnerCore::UpdateOnce() {
  const int64_t u = ++metrics_.updates_worker;
  UpdateWorker(u % config_.worker_actor_every == 0);
  if (!config_.hierarchical()) return;
  if (u % config_.manager_critic_every == 0) UpdateManagerCritic();
  if (u % config_.manager_actor_every == 0) UpdateManagerActor();
}

void LearnerCore::UpdateWorker(bool with_actor) {
  if (worker_frozen_) return;  // a transferred worker keeps its parameters exactly
  WorkerBatch& b = worker_batch_;
  if (config_.algo == Algo::kHac) {
    replay_.SampleWorkerHindsight(config_.batch_size, config_.hac_hindsight_goal_fraction, rng_,
                                  &b);
  } else {
    replay_.SampleWorker(config_.batch_size, rng_, &b);
  }
  const CriticStats stats =
      worker_.UpdateCritics(b.state, b.action, b.reward, b.next_state, b.not_done, rng_);
  metrics_.critic_loss_worker = stats.loss;
  metrics_.q_worker_critic = stats.q_mean;
  if (with_actor) {
    metrics_.actor_loss_worker = worker_.UpdateActor(b.state);
    worker_.UpdateTargets();
  }
}

void LearnerCore::UpdateManagerCritic() {
  CHER_DEMAND(manager_.has_value());
  ManagerBatch& b = manager_critic_batch_;
  replay_.SampleManager(config_.batch_size, rng_, &b, /*whole_periods=*/hiro_.has_value());
  if (hiro_) {
    nn::Mlp& actor = worker_.actor();
    hiro_->Relabel(
        &b,
        [&actor](const nn::Matrix& state, nn::Matrix* action) { *action = actor.Forward(state); },
        rng_);
  }
  const bool hac = config_.algo == Algo::kHac;
  if (hac) {
    BuildHacManagerBatch(b, task_.goals, config_.manager.gamma, config_.hac_threshold, &hac_batch_);
  }
  const ManagerBatch& t = hac ? hac_batch_ : b;
  const CriticStats stats = manager_->UpdateCritics(
      ManagerInput(task_, t.state, t.image, &manager_in_), t.goal, t.reward,
      ManagerInput(task_, t.next_state, t.next_image, &manager_next_in_), t.not_done, rng_);
  ++metrics_.updates_manager;
  metrics_.critic_loss_manager = stats.loss;
  q_manager_ = stats.q_mean;
  // the worker's value under the manager's current goals: q_worker, and the λ loss's input
  const nn::Matrix goal0 =
      manager_->actor().Forward(ManagerInput(task_, b.state, b.image, &manager_in_));
  const double q_worker = ComputeWorkerValue(b, goal0, /*with_grad=*/false).mean;
  metrics_.q_worker = q_worker;
  if (config_.algo == Algo::kCher && config_.delta &&
      metrics_.updates_manager > config_.lambda_start_updates) {
    AdaptLambda(q_worker);
  }
  metrics_.lambda = lambda();
}

void LearnerCore::AdaptLambda(double q_worker) {
  if (config_.algo != Algo::kCher || !config_.delta) return;
  // L(ℓ) = λ·stopgrad(q_worker − δ) with λ = exp(ℓ): dL/dℓ = λ·(q_worker − δ), so λ grows while
  // the worker's value sits below δ and shrinks above it; exp keeps it positive
  const double lam = lambda();
  const double gap = q_worker - *config_.delta;
  metrics_.lambda_loss = lam * gap;
  nn::Vector grad = nn::Vector::Constant(1, static_cast<float>(lam * gap));
  CHER_THROW_UNLESS(grad.allFinite(), "the λ gradient is not finite (q_worker ", q_worker, ")");
  lambda_opt_.Step(grad, log_lambda_);
}

void LearnerCore::UpdateManagerActor() {
  ManagerBatch& b = manager_batch_;
  replay_.SampleManager(config_.batch_size, rng_, &b);
  metrics_.actor_loss_manager = ManagerActorLoss(b, lambda(), /*with_grad=*/true);
  manager_->ApplyActorGrads();
  manager_->UpdateTargets();
}

WorkerValue LearnerCore::ComputeWorkerValue(const ManagerBatch& b, const nn::Matrix& goal0,
                                            bool with_grad) {
  const TaskShape& s = task_.shape;
  const GoalSpace& goals = task_.goals;
  const int batch = static_cast<int>(goal0.cols());
  const int obs_dim = s.obs_dim;
  const int goal_dim = s.goal_dim;
  // g_i = h carried from g0: s_0 + g0 − s_i (relative; dg_i/dg0 = I) or g0 (absolute)
  goal_i_.resize(goal_dim, batch);
  for (int j = 0; j < batch; ++j) {
    for (int i = 0; i < goal_dim; ++i) {
      const int idx = goals.indices()[i];
      goal_i_(i, j) = goals.mode() == envs::GoalMode::kRelative
                          ? b.start_obs(idx, j) + goal0(i, j) - b.worker_obs(idx, j)
                          : goal0(i, j);
    }
  }
  WorkerValue out;
  out.grad_goal.resize(goal_dim, with_grad ? batch : 0);
  // the intrinsic reward term and its gradient
  double sum = 0.0;
  std::vector<float> grad_r(goal_dim);
  for (int j = 0; j < batch; ++j) {
    const float r = goals.IntrinsicRewardAndGrad(b.worker_obs.col(j).data(), goal_i_.col(j).data(),
                                                 b.worker_next_obs.col(j).data(), grad_r.data());
    sum += r;
    if (with_grad) {
      for (int i = 0; i < goal_dim; ++i) out.grad_goal(i, j) = grad_r[i];
    }
  }
  // the critic term
  nn::Mlp& critic = worker_.critic1();
  critic_in_.resize(obs_dim + goal_dim + s.action_dim, batch);
  critic_in_.topRows(obs_dim) = b.worker_obs;
  critic_in_.middleRows(obs_dim, goal_dim) = goal_i_;
  const bool paper = config_.cg_form == CooperativeGradientForm::kPaper;
  if (paper) {
    worker_in_.resize(obs_dim + goal_dim, batch);
    worker_in_.topRows(obs_dim) = b.worker_obs;
    worker_in_.bottomRows(goal_dim) = goal_i_;
    critic_in_.bottomRows(s.action_dim) = worker_.actor().Forward(worker_in_);
  } else {
    critic_in_.bottomRows(s.action_dim) = b.worker_action;
  }
  sum += critic.Forward(critic_in_).sum();
  out.mean = sum / batch;
  if (!with_grad) return out;
  grad_out_.setOnes(1, batch);
  const nn::Matrix& grad_critic_in = critic.Backward(grad_out_, nn::kInputGrads);
  if (paper) {
    // through the worker's action into the critic's action input; the critic's goal input held
    const nn::Matrix& grad_worker_in =
        worker_.actor().Backward(grad_critic_in.bottomRows(s.action_dim), nn::kInputGrads);
    out.grad_goal += grad_worker_in.bottomRows(goal_dim);
  } else {
    out.grad_goal += grad_critic_in.middleRows(obs_dim, goal_dim);
  }
  return out;
}

double LearnerCore::ManagerActorLoss(const ManagerBatch& b, double lambda, bool with_grad) {
  CHER_DEMAND(manager_.has_value());
  const int batch = static_cast<int>(b.state.cols());
  const int goal_dim = task_.shape.goal_dim;
  nn::Mlp& actor = manager_->actor();
  nn::Mlp& critic = manager_->critic1();
  const nn::Matrix& state = ManagerInput(task_, b.state, b.image, &manager_in_);
  const nn::Matrix goal0 = actor.Forward(state);
  nn::Matrix manager_in(state.rows() + goal_dim, batch);
  manager_in.topRows(state.rows()) = state;
  manager_in.bottomRows(goal_dim) = goal0;
  double loss = -critic.Forward(manager_in).mean();
  // the cooperative term −λ·mean(r_w + Q_w1)
  WorkerValue value;
  const bool cooperative = lambda != 0.0;
  if (cooperative) {
    value = ComputeWorkerValue(b, goal0, with_grad);
    loss -= lambda * value.mean;
  }
  if (!with_grad) return loss;
  grad_out_.setConstant(1, batch, -1.0f / static_cast<float>(batch));
  grad_goal_ = critic.Backward(grad_out_, nn::kInputGrads).bottomRows(goal_dim);
  if (cooperative) grad_goal_ -= static_cast<float>(lambda / batch) * value.grad_goal;
  actor.ZeroGrad();
  actor.Backward(grad_goal_, nn::kParamGrads);
  return loss;
}

WeightsVersion LearnerCore::PolicyWeights() const {
  WeightsVersion w;
  auto add = [&w](const char* name, const nn::Mlp& net) {
    // a NaN weight behind a ReLU can leave every loss finite; actors must never act on it
    CHER_THROW_UNLESS(
        nn::AllFinite(net.params()), "the ", name,
        " has non-finite parameters: the learning diverged; refusing to publish them");
    w.net_names.push_back(name);
    w.net_params.emplace_back(net.params().data(), net.params().data() + net.num_params());
  };
  add("worker_actor", worker_.actor());
  if (manager_) add("manager_actor", manager_->actor());
  return w;
}

void LearnerCore::Save(std::ostream& out_stream, bool with_replay) const {
  BinaryWriter out(&out_stream);
  out.WriteTag(kCheckpointMagic);
  out.WriteString(AlgoName(config_.algo));
  out.Write(task_.shape);
  out.Write(rng_.state());
  out.Write(metrics_);
  out.Write(learning_started_at_);
  out.WriteArray(log_lambda_.data(), 1);
  SaveAdam(lambda_opt_, out);
  worker_.Save(out);
  if (manager_) manager_->Save(out);
  out.Write<int8_t>(worker_frozen_);  // a resumed transfer run keeps its worker frozen
  out.Write<int8_t>(with_replay);
  if (with_replay) replay_.Save(out);
  out.WriteTag("end");
  out.Check();
}

void LearnerCore::Load(std::istream& in_stream) {
  BinaryReader in(&in_stream);
  in.ExpectTag(kCheckpointMagic);
  const std::string algo = in.ReadString();
  CHER_THROW_UNLESS(algo == AlgoName(config_.algo), "checkpoint was written by algorithm '", algo,
                    "', this learner runs '", AlgoName(config_.algo), "'");
  const auto shape = in.Read<TaskShape>();
  CHER_THROW_UNLESS(
      shape.obs_dim == task_.shape.obs_dim && shape.goal_dim == task_.shape.goal_dim &&
          shape.action_dim == task_.shape.action_dim &&
          shape.context_dim == task_.shape.context_dim,
      "checkpoint task sizes (obs ", shape.obs_dim, ", context ", shape.context_dim, ", goal ",
      shape.goal_dim, ", action ", shape.action_dim, ") differ from this learner's (obs ",
      task_.shape.obs_dim, ", context ", task_.shape.context_dim, ", goal ", task_.shape.goal_dim,
      ", action ", task_.shape.action_dim, ")");
  rng_.set_state(in.Read<Rng::State>());
  metrics_ = in.Read<LearnerMetrics>();
  learning_started_at_ = in.Read<int64_t>();
  in.ReadArrayInto(log_lambda_.data(), 1);
  LoadAdam(&lambda_opt_, in);
  worker_.Load(in);
  if (manager_) manager_->Load(in);
  worker_frozen_ = in.Read<int8_t>() != 0;
  if (in.Read<int8_t>()) replay_.Load(in);
  in.ExpectTag("end");
}

}  // namespace cher::rl
