#pragma once
/// @file
/// The hierarchical replay buffer: whole meta-periods (the manager's transition and the k worker
/// steps under its goal), fed chunk by chunk from several actors at once, sampled uniformly.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/messages/messages.h"
#include "common/nn/mlp.h"
#include "common/rl/goals.h"
#include "common/util/binary_io.h"
#include "common/util/rng.h"

namespace cher::rl {

/// Sizes of one task as the learning core sees it.
struct TaskShape {
  int obs_dim = 0;      ///< worker observation
  int context_dim = 0;  ///< manager-only extras
  int goal_dim = 0;     ///< 0 for flat TD3
  int action_dim = 0;
};

/// A batch for a worker (or flat) TD3 critic/actor update; one sample per column.
struct WorkerBatch {
  nn::Matrix state;       ///< [obs; goal] (hierarchical) or [obs; context] (flat)
  nn::Matrix action;      ///< stored action
  nn::Matrix reward;      ///< 1 × B: intrinsic reward, or scaled environment reward (flat)
  nn::Matrix next_state;  ///< [obs'; h(obs, goal, obs')] or [obs'; context']
  nn::Matrix not_done;    ///< 1 × B: 0 at terminal steps, else 1
};

/// A batch for a manager update, with one worker step drawn from each sampled period.
struct ManagerBatch {
  nn::Matrix state;       ///< [obs_0; context_0] at the period start
  nn::Matrix goal;        ///< the goal the manager chose at the period start
  nn::Matrix reward;      ///< 1 × B: scaled sum of the period's environment rewards
  nn::Matrix next_state;  ///< [obs'; context'] after the period's last step
  nn::Matrix not_done;    ///< 1 × B
  // the worker step i of the period (for the cooperative gradient)
  nn::Matrix start_obs;        ///< obs_0 (to carry the goal to step i through h)
  nn::Matrix worker_obs;       ///< obs_i
  nn::Matrix worker_next_obs;  ///< obs_{i+1}
  nn::Matrix worker_action;    ///< stored a_i
  std::vector<int8_t> tested;  ///< whether the period was acted as a HAC subgoal test
  // the frames the manager sees, as floats in [0, 1] (byte / 255), only for a task with frames
  nn::Matrix image;       ///< the frame at the period start (image_bytes × B)
  nn::Matrix next_image;  ///< the frame after the period's last step
  // the whole period, filled only when SampleManager is asked for it (HIRO); step i of column j
  // at rows i·dim .. (i+1)·dim − 1, steps at and after period_length[j] undefined
  nn::Matrix period_obs;           ///< obs_0 .. obs_{k−1} (obs_dim·k × B)
  nn::Matrix period_action;        ///< a_0 .. a_{k−1} (action_dim·k × B)
  std::vector<int> period_length;  ///< steps in each sampled period (1 .. k)
};

/// Why a chunk (or part of one) did not reach the buffer.
struct IngestCounters {
  int64_t chunks = 0;  ///< chunks accepted
  int64_t steps = 0;   ///< steps accepted into a period
  int64_t rejected_dimensions = 0;
  int64_t rejected_non_finite = 0;
  int64_t lost_chunks = 0;        ///< seq gaps
  int64_t duplicate_or_late = 0;  ///< seq at or below one already ingested
  int64_t restarts = 0;           ///< new incarnations of a known actor
  int64_t steps_dropped = 0;      ///< steps of periods cut by a gap or restart
  int64_t periods = 0;            ///< periods committed
};

/// Outcome of HierarchicalReplay::Ingest.
enum class IngestStatus { kAccepted, kRejectedDimensions, kRejectedNonFinite, kDuplicateOrLate };

/// How a goal-conditioned worker's transitions are drawn (a flat agent, goal_dim 0, always cuts
/// its bootstrap at terminations and samples every step).
struct WorkerSampling {
  /// Samples keep their bootstrap at an environment termination (h-baselines; its rewards are
  /// negative distances, so a cut would make ending the episode — falling — the worker's cheapest
  /// way out of a goal). The manager's samples always stop there.
  bool bootstraps_at_termination = true;
  /// A period's last step is drawn too. false is h-baselines' sampler, which draws step i of a
  /// period of L steps from 0 … L − 2 (the only step when L = 1): every bootstrap state s_{i+1}
  /// is then the start of another sampled step with the goal h carried to it, and the transition
  /// into an episode's end (a fall) never reaches the worker's critic. Also the step the CHER
  /// gradient uses.
  bool samples_period_end = false;
};

/// The replay buffer and the per-actor assembly of chunks into periods.
class HierarchicalReplay {
 public:
  /// @param capacity_transitions worker transitions held (capacity_transitions / k periods).
  /// @param image_bytes bytes of the frame each chunk step carries (0: none). Only the manager
  /// sees frames, so a period keeps two: at its start and after its last step.
  HierarchicalReplay(const TaskShape& shape, const GoalSpace& goals, int meta_period,
                     int64_t capacity_transitions, double reward_scale,
                     WorkerSampling worker_sampling = {}, int image_bytes = 0);

  /// Validates `chunk` (dimensions, finite values) and appends its steps to the actor's open
  /// period, committing periods as they complete (k steps, or an episode end). A seq gap or a new
  /// incarnation discards the open period: two streams are never stitched together.
  IngestStatus Ingest(const TransitionChunk& chunk);

  /// Worker transitions held, and periods held.
  int64_t size_transitions() const { return size_transitions_; }
  int64_t size_periods() const { return size_periods_; }
  int64_t capacity_periods() const { return capacity_periods_; }
  const IngestCounters& counters() const { return counters_; }
  const TaskShape& shape() const { return shape_; }

  /// Uniform over the stored (period, step) pairs the worker draws from (WorkerSampling); not_done
  /// is 0 only at terminal steps, and for a goal-conditioned worker that bootstraps at termination
  /// never. @pre size_transitions() > 0.
  void SampleWorker(int batch_size, Rng& rng, WorkerBatch* batch) const;
  /// Uniform over periods, with a uniform step of each that the worker draws from; with
  /// `whole_periods` also every step's observation and action (period_obs, period_action,
  /// period_length). @pre size_periods() > 0.
  void SampleManager(int batch_size, Rng& rng, ManagerBatch* batch,
                     bool whole_periods = false) const;

  /// The stored meta-period length (the learner's k).
  int meta_period() const { return k_; }
  int image_bytes() const { return image_bytes_; }

  /// A worker batch where each sample, with probability `fraction`, has its goal replaced by the
  /// goal h-consistent with the period's end (HAC hindsight goals: relative s_end − s_i, absolute
  /// s_end over the goal indices), its intrinsic reward recomputed. @pre goal_dim > 0.
  void SampleWorkerHindsight(int batch_size, double fraction, Rng& rng, WorkerBatch* batch) const;

  /// Writes / restores the whole buffer, open periods included.
  void Save(BinaryWriter& out) const;
  void Load(BinaryReader& in);

 private:
  // the steps of one open period of one actor stream
  struct OpenPeriod {
    int64_t incarnation = 0;
    int64_t next_seq = 0;
    bool started = false;  // a period_start step has been seen since the stream (re)started
    int length = 0;
    std::vector<float> obs, next_obs, context, next_context, goal, action, reward;
    std::vector<int8_t> done, truncated, tested;
    std::vector<uint8_t> first_image, last_next_image;  // frames at the start and after the end
  };

  bool Validate(const TransitionChunk& chunk, IngestStatus* status) const;
  void AppendStep(const TransitionChunk& chunk, int t, OpenPeriod* open);
  void Commit(OpenPeriod* open);
  void ResetOpen(OpenPeriod* open);
  int64_t StepIndex(int64_t period, int step) const { return period * k_ + step; }
  // the steps of period p the worker draws from: its first WorkerSteps(p)
  int WorkerSteps(int64_t period) const;
  // a (period, step) pair uniform over those the worker draws from
  // a worker batch of `batch_size` columns whose states have `state_dim` rows
  void SizeWorkerBatch(int state_dim, int batch_size, WorkerBatch* b) const;
  void PickWorkerStep(Rng& rng, int64_t* period, int* step) const;

  TaskShape shape_;
  GoalSpace goals_;
  int k_;
  double reward_scale_;
  bool worker_cuts_at_termination_;  // false for a goal-conditioned worker that bootstraps
  bool worker_samples_period_end_;   // true for a flat agent
  int image_bytes_;
  int64_t capacity_periods_;
  int64_t head_ = 0;  // next period slot to write
  int64_t size_periods_ = 0;
  int64_t size_transitions_ = 0;
  IngestCounters counters_;
  std::map<int32_t, OpenPeriod> open_;  // by actor id

  // storage, period-major: step (p, i) at row p·k + i
  std::vector<int> length_;
  std::vector<float> obs_, next_obs_, context_, next_context_, goal_, action_, reward_;
  std::vector<float> worker_reward_;  // intrinsic (hierarchical) or scaled env reward (flat)
  std::vector<int8_t> done_, truncated_, tested_;
  std::vector<uint8_t> first_image_, end_image_;  // per period: frames at its start, after its end
};

}  // namespace cher::rl
