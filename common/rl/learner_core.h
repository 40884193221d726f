#pragma once
/// @file
/// The learning core: replay, worker and manager TD3, the CHER cooperative gradient and dynamic λ,
/// driven by ingested chunks. Knows nothing about LCM or processes.

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/messages/messages.h"
#include "common/rl/config.h"
#include "common/rl/hiro.h"
#include "common/rl/replay.h"
#include "common/rl/td3.h"

namespace cher::rl {

/// Everything about the task the core needs (built from an envs::EnvSpec by TaskFromSpec).
struct TaskSpec {
  TaskShape shape;
  std::vector<float> action_low, action_high;
  GoalSpace goals;  ///< empty for flat TD3
  /// The frame the manager sees (0 × 0 × 0 without one) and the worker-observation indices it
  /// is not shown (manager_input.h).
  nn::ImageShape image;
  std::vector<int> manager_hidden_obs;
};

/// The task of an environment spec for `algo` (flat TD3 has no goals).
TaskSpec TaskFromSpec(const envs::EnvSpec& spec, Algo algo);

/// Latest training figures (progress.csv's learning columns).
struct LearnerMetrics {
  int64_t steps = 0;            ///< environment steps ingested
  int64_t updates_worker = 0;   ///< worker critic updates
  int64_t updates_manager = 0;  ///< manager critic updates
  double critic_loss_worker = 0.0;
  double actor_loss_worker = 0.0;
  double critic_loss_manager = 0.0;
  double actor_loss_manager = 0.0;
  double q_worker_critic = 0.0;  ///< mean worker critic-1 value on the last worker batch
  double lambda = 0.0;
  double lambda_loss = 0.0;
  double q_worker = 0.0;  ///< mean of Q_w1 + r_w that the λ loss uses
};

/// The worker's value term of the manager actor loss, on one manager batch.
struct WorkerValue {
  double mean = 0.0;     ///< mean over the batch of r_w + Q_w1 (q_worker)
  nn::Matrix grad_goal;  ///< d mean / d g0 per sample, times batch size (goal_dim × B)
};

/// The learner's state and its update schedule.
class LearnerCore {
 public:
  /// @throws cher::Error for an invalid config or a task that does not fit the algorithm.
  LearnerCore(const RlConfig& config, const TaskSpec& task);

  /// Validates and stores a chunk's steps (see HierarchicalReplay::Ingest).
  IngestStatus Ingest(const TransitionChunk& chunk);

  /// Runs the updates owed for the steps ingested so far (updates_per_step worker critic updates
  /// per step, once learning_starts transitions are held) and returns how many worker updates ran.
  int64_t RunDueUpdates();

  /// One worker update (index u = updates + 1): the critic, and on every worker_actor_every-th the
  /// actor and targets; on every manager_critic_every-th the manager critic and λ, on every
  /// manager_actor_every-th the manager actor and targets.
  void UpdateOnce();

  /// One manager critic update (and λ step): on a fresh manager batch, relabelled by HIRO or
  /// turned into HAC's hindsight and penalty transitions. Called by UpdateOnce.
  void UpdateManagerCritic();

  /// The batch the last manager critic update trained on (after HIRO / HAC processing).
  const ManagerBatch& last_manager_critic_batch() const {
    return config_.algo == Algo::kHac ? hac_batch_ : manager_critic_batch_;
  }

  /// Loads the worker (actor, critics, targets) from a learner checkpoint (Save's format, any
  /// hierarchical algorithm, any environment) and freezes it: no worker update runs afterwards.
  /// Also done by the constructor when config.transfer_worker names a file.
  /// @throws cher::Error when the checkpoint's worker observation, goal or action sizes differ
  /// from this task's, naming both.
  void LoadTransferWorker(std::istream& in);
  /// The same from a policy file's "worker" section (SaveWorkerForTransfer's bytes): the actor
  /// and critics as kept, the targets equal to them (a frozen worker never updates them).
  /// @throws cher::Error when a network's size differs from this task's worker's, naming it.
  void LoadTransferWorkerFromPolicy(std::string_view worker_section);
  /// The worker's actor, critic 1 and critic 2 as a policy file keeps them; "" for flat TD3.
  std::string SaveWorkerForTransfer() const;
  bool worker_frozen() const { return worker_frozen_; }

  /// The worker's value term for a manager batch, with its gradient when `with_grad`.
  /// Paper form: r_w(s_i, g_i, s_i') + Q_w1(s_i, g_i held, π_w(s_i, g_i)); code form:
  /// r_w + Q_w1(s_i, g_i, a_i stored). g_i = h carried from g0 (the manager's output).
  WorkerValue ComputeWorkerValue(const ManagerBatch& batch, const nn::Matrix& goal0,
                                 bool with_grad);

  /// The manager actor loss of DESIGN.md §6 on `batch` at λ (exposed for gradient checks), and,
  /// when grad is given, dL/dθ_m into the manager actor's grads().
  double ManagerActorLoss(const ManagerBatch& batch, double lambda, bool with_grad);

  /// One dynamic-λ step given the worker's value q_worker (DESIGN.md §6); a no-op unless the
  /// algorithm is cher with δ set. Called by UpdateOnce after lambda_start_updates manager updates.
  void AdaptLambda(double q_worker);

  /// The policies actors need: "worker_actor", and "manager_actor" when hierarchical.
  /// @throws cher::Error naming the network when one has a non-finite parameter.
  WeightsVersion PolicyWeights() const;

  const LearnerMetrics& metrics() const { return metrics_; }
  /// The mean manager critic-1 value on the last manager critic batch (0 before one, and for
  /// flat TD3). Apart from LearnerMetrics, whose layout checkpoints keep: a diagnostic only.
  double q_manager() const { return q_manager_; }
  const HierarchicalReplay& replay() const { return replay_; }
  const RlConfig& config() const { return config_; }
  const TaskSpec& task() const { return task_; }
  double lambda() const;
  Td3& worker() { return worker_; }
  Td3* manager() { return manager_ ? &*manager_ : nullptr; }
  Rng& rng() { return rng_; }

  /// Writes / restores the whole learner (networks, targets, optimizers, λ, counters, RNG, and
  /// the replay unless `with_replay` is false), so a restored learner continues bit-identically.
  void Save(std::ostream& out, bool with_replay = true) const;
  void Load(std::istream& in);

 private:
  void UpdateWorker(bool with_actor);
  void UpdateManagerActor();

  RlConfig config_;
  TaskSpec task_;
  Rng rng_;
  HierarchicalReplay replay_;
  Td3 worker_;
  std::optional<Td3> manager_;
  // dynamic λ: λ = exp(ℓ), ℓ trained by Adam
  nn::Vector log_lambda_;  // one value, ℓ
  nn::Adam lambda_opt_;
  int64_t learning_started_at_ = -1;  // steps when learning began, -1 before
  LearnerMetrics metrics_;
  WorkerBatch worker_batch_;
  ManagerBatch manager_batch_, manager_critic_batch_, hac_batch_;
  std::optional<HiroRelabeler> hiro_;
  bool worker_frozen_ = false;
  double q_manager_ = 0.0;
  nn::Matrix goal_i_, worker_in_, critic_in_, grad_out_, grad_goal_;
  nn::Matrix manager_in_, manager_next_in_;  // ManagerInput's workspaces
};

}  // namespace cher::rl
