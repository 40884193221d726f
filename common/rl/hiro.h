#pragma once
/// @file
/// HIRO's off-policy correction (paper appendix D): each sampled manager transition's goal is
/// replaced by the candidate that makes the stored worker actions most likely under the current
/// worker policy.

#include <functional>
#include <vector>

#include "common/nn/mlp.h"
#include "common/rl/goals.h"
#include "common/rl/replay.h"
#include "common/util/rng.h"

namespace cher::rl {

/// The worker policy the relabeller scores with: actions (action_dim × N) for worker states
/// [obs; goal] (N columns). The learner passes its worker actor; tests may inject another.
using WorkerPolicy = std::function<void(const nn::Matrix& state, nn::Matrix* action)>;

/// Builds the candidate goals, scores them and relabels a manager batch.
class HiroRelabeler {
 public:
  /// @param candidates goals per period (≥ 2): the original, s_{t+k} − s_t (relative; s_{t+k}
  ///   absolute), and candidates − 2 drawn from N(that, σ²) with σ half of each goal dimension's
  ///   half-width, all clipped to the goal space.
  /// @param action_sigma σ of the stored actions per action dimension.
  HiroRelabeler(const TaskShape& shape, const GoalSpace& goals, int meta_period, int candidates,
                std::vector<float> action_sigma);

  /// The candidates of column `col` of `batch` (goal_dim × candidates), drawn with `rng`.
  void Candidates(const ManagerBatch& batch, int col, Rng& rng, nn::Matrix* out) const;

  /// Log-likelihood (up to a constant) of column `col`'s stored actions when the period's goal
  /// is each column of `candidates`: Σ_i −½‖(a_i − π(s_i, g̃_i))/σ‖², g̃ carried by h. One
  /// score per candidate into `scores`.
  void Score(const ManagerBatch& batch, int col, const nn::Matrix& candidates,
             const WorkerPolicy& policy, std::vector<double>* scores);

  /// Replaces every goal of `batch` (filled with whole periods) by its best candidate.
  /// @returns the fraction of columns whose goal changed.
  double Relabel(ManagerBatch* batch, const WorkerPolicy& policy, Rng& rng);

  int candidates() const { return candidates_; }

 private:
  // Fills state_ with [obs_i; g̃_i] for every (candidate, step) of one period, candidate-major.
  void BuildStates(const ManagerBatch& batch, int col, const nn::Matrix& candidates);

  TaskShape shape_;
  GoalSpace goals_;
  int k_;
  int candidates_;
  std::vector<float> action_sigma_;
  nn::Matrix cand_, state_, action_;
  std::vector<float> carry_;
  std::vector<double> scores_;
};

}  // namespace cher::rl
