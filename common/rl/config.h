#pragma once
/// @file
/// Configuration of the learning core: one plain struct per part, SI units, the paper's and the
/// authors' code's defaults (DESIGN.md §6).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/nn/precision.h"

namespace cher::rl {

/// The largest fixed λ accepted: far past any the paper tried ([0.005, 0.01]), but a bound, so a
/// typo like 1e999 (inf) is refused before anything starts.
inline constexpr double kMaxLambda = 1e3;
/// The largest step budget accepted (10¹² steps: centuries of this machine).
inline constexpr int64_t kMaxSteps = 1'000'000'000'000;

/// Which learning algorithm: flat TD3, or the hierarchy without (hrl) or with (cher) the
/// cooperative gradient, or the paper's hierarchical baselines HIRO (off-policy goal relabelling)
/// and HAC (hindsight transitions and subgoal testing).
enum class Algo { kTd3, kHrl, kCher, kHiro, kHac };

/// Parses "td3", "hrl", "cher", "hiro", "hac". @throws cher::Error naming the known ones.
Algo ParseAlgo(const std::string& name);
/// The name ParseAlgo reads.
const char* AlgoName(Algo algo);

/// Which CHER manager-actor loss (DESIGN.md §6).
enum class CooperativeGradientForm {
  kPaper,  ///< the theorem: through r_w and π_w(s_w, g) into Q_w's action input, goal input held
  kCode,   ///< the authors' code: through r_w and Q_w's goal input with the stored action
};

/// Parses "paper" or "code". @throws cher::Error otherwise.
CooperativeGradientForm ParseCgForm(const std::string& name);
const char* CgFormName(CooperativeGradientForm form);

/// TD3 for one level (paper appendix D; noise figures from the authors' code).
struct Td3Config {
  std::vector<int> hidden = {256, 256};
  float actor_lr = 3e-4f;
  float critic_lr = 3e-4f;
  float gamma = 0.99f;
  float tau = 5e-3f;
  float target_noise = 0.2f;       ///< target policy smoothing σ, as a fraction of the half-range
  float target_noise_clip = 0.5f;  ///< its clip, as a fraction of the half-range
  float huber_delta = 1.0f;        ///< Huber loss threshold of the critic loss
  /// How the level's networks (actor, critics, targets) multiply in their batched passes
  /// (nn::Mlp::SetPrecision); the actors' single-sample inference is float at either.
  nn::Precision precision = nn::Precision::kFp32;
};

/// The whole learning core.
struct RlConfig {
  Algo algo = Algo::kCher;
  uint64_t seed = 0;
  int meta_period = 10;  ///< k: worker steps per manager goal
  int batch_size = 128;
  int64_t buffer_transitions = 200000;  ///< worker transitions held (as meta-periods of k)
  /// Worker transitions in replay before updates start. A run's config resolves it to
  /// exploration.random_steps unless set (h-baselines: no updates during the random steps).
  int64_t learning_starts = 1000;
  double updates_per_step = 1.0;  ///< worker critic updates per ingested environment step
  int worker_actor_every = 2;     ///< worker actor and targets every this many worker updates
  /// Manager critic (and λ) every this many worker updates, as the other two periods: at
  /// updates_per_step = 1 that is every 10 environment steps (the paper's); at 2, twice as
  /// often, the rate of h-baselines' meta_update_freq, whose every rollout iteration runs
  /// nb_train_steps updates with the same flags (rla:1147-1178 at HEAD).
  int manager_critic_every = 10;
  /// Manager actor and targets every this many worker updates: 10, as the authors' code ran (its
  /// flag bug); the paper says 20 (docs/FIDELITY.md).
  int manager_actor_every = 10;
  double reward_scale = 1.0;  ///< applied once to the environment reward
  /// The goal-conditioned worker keeps its bootstrap at environment terminations (h-baselines;
  /// see HierarchicalReplay). false cuts it there like the manager's.
  bool worker_bootstraps_at_termination = true;
  /// The goal-conditioned worker's samples (and the CHER gradient's worker step) include each
  /// period's last step. false is h-baselines' sampler (see WorkerSampling; docs/FIDELITY.md).
  bool worker_samples_period_end = false;
  Td3Config worker;
  Td3Config manager;

  /// Fixed λ (CHER); hrl forces 0. Ignored when delta is set.
  double lambda = 0.01;
  /// Target worker value δ for dynamic λ (intrinsic return units, usually negative).
  std::optional<double> delta;
  double lambda_log_init = -4.2;        ///< ℓ₀, λ = exp(ℓ)
  float lambda_lr = 3e-4f;              ///< Adam learning rate on ℓ
  int64_t lambda_start_updates = 1000;  ///< manager critic updates before λ adapts
  // The authors' form by default: the paper's λ were tuned on it and campaign row 3 found it the
  // one that carries the effect (docs/FIDELITY.md); "paper" differentiates the theorem.
  CooperativeGradientForm cg_form = CooperativeGradientForm::kCode;

  // HIRO (paper appendix D): goal candidates scored per sampled meta-period. The authors' call
  // passes 8 where the paper's table says 10; the figures were made with 8 (docs/FIDELITY.md).
  int hiro_candidates = 8;  ///< original, s_{t+k} − s_t, and the rest Gaussian around it
  /// σ of the stored worker actions as a fraction of the half-range (the actors' exploration
  /// noise; the run config copies exploration.noise here).
  double hiro_action_noise = 0.1;
  // HAC (paper appendix D)
  double hac_test_rate = 0.3;  ///< fraction of periods acted as subgoal tests (worker noiseless)
  double hac_threshold = 0.1;  ///< a goal is reached within this distance over the goal indices
  double hac_hindsight_goal_fraction = 0.5;  ///< worker samples given a hindsight goal
  /// A learner checkpoint whose worker (actor and critics) is loaded and frozen (empty: none).
  std::string transfer_worker;

  bool hierarchical() const { return algo != Algo::kTd3; }

  /// @throws cher::Error naming the first impossible value.
  void Validate() const;
};

}  // namespace cher::rl
