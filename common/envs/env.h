#pragma once
/// @file
/// The one environment interface that every MuJoCo and SUMO task implements, and the facts about
/// a task (sizes, bounds, goal space) that actor and learner need.

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cher::envs {

/// How the manager's goals are read (DESIGN.md §6).
enum class GoalMode {
  kRelative,  ///< egocentric: g is an offset from the current state, h(s, g, s') = s + g − s'
  kAbsolute,  ///< g is a desired state (e.g. desired speeds), h(s, g, s') = g
};

/// Everything fixed about a task once it is constructed.
struct EnvSpec {
  std::string name;                 ///< registry name, e.g. "ant-maze"
  int obs_dim = 0;                  ///< worker observation size
  int context_dim = 0;              ///< manager-only extras (target, sensors), appended for it
  std::vector<double> action_low;   ///< per-dimension action bounds (size = action dim)
  std::vector<double> action_high;  ///< per-dimension action bounds
  std::vector<int> goal_indices;    ///< worker-observation indices the goal refers to
  std::vector<double> goal_low;     ///< manager goal bounds (size = goal dim)
  std::vector<double> goal_high;    ///< manager goal bounds
  GoalMode goal_mode = GoalMode::kRelative;
  int horizon = 0;               ///< steps before an episode is truncated
  double reward_scale = 1.0;     ///< applied once, by the learner, to the manager's reward
  double default_lambda = 0.01;  ///< the paper's fixed-λ default for this task
  /// The largest |environment reward| one step can give (unscaled), so that a critic whose
  /// values leave what the rewards allow is seen to have diverged; 0 where it is not known.
  double reward_bound = 0.0;
  /// The paper's cooperation ratio ρ for dynamic λ (δ = (1 − ρ)·J): "δ at 25 % of the HRL worker
  /// return" on Ant Gather is ρ = 0.75, "75 %" everywhere else ρ = 0.25 (paper appendix).
  double default_coop_ratio = 0.25;
  /// Whether the task defines success (the mazes); traffic and Gather are scored by return.
  bool has_success = true;
  /// Info values whose end-of-episode value evaluation averages into eval.csv.
  std::vector<std::string> eval_extras;
  std::vector<std::string> info_names;            ///< named per-step values; includes "success"
  std::vector<std::vector<double>> eval_targets;  ///< evaluation targets (may be empty)
  /// The image the manager sees beside its state (the visual tasks): image_height × image_width
  /// RGB bytes, rows from the top, channel fastest; 0 × 0 for a task without one.
  int image_height = 0;
  int image_width = 0;
  /// Worker-observation indices the manager is not shown (zeroed in its input): the visual task's
  /// x, y, which the manager must read from the image instead. The worker sees them.
  std::vector<int> manager_hidden_obs;

  int action_dim() const { return static_cast<int>(action_low.size()); }
  /// The index of info value `name` in info_names, or -1 when the task has none of that name.
  int info_index(const std::string& info_name) const {
    for (size_t i = 0; i < info_names.size(); ++i) {
      if (info_names[i] == info_name) return static_cast<int>(i);
    }
    return -1;
  }
  int goal_dim() const { return static_cast<int>(goal_indices.size()); }
  /// Bytes of one image (0 without one).
  int image_bytes() const { return image_height * image_width * kImageChannels; }
  static constexpr int kImageChannels = 3;
};

/// Options a run's config may override; each environment rejects keys of `params` it does not
/// know, naming them.
struct EnvOptions {
  std::optional<int> horizon;            ///< override of EnvSpec::horizon
  std::optional<double> reward_scale;    ///< override of EnvSpec::reward_scale
  std::map<std::string, double> params;  ///< environment-specific numeric options
};

/// Where a step or reset writes the observation; sized by the caller from the spec, so stepping
/// allocates nothing.
struct Observation {
  std::vector<double> worker;   ///< obs_dim values
  std::vector<double> context;  ///< context_dim values
  std::vector<uint8_t> image;   ///< spec.image_bytes() values (empty without an image)

  /// An observation sized for `spec`.
  static Observation For(const EnvSpec& spec) {
    return {std::vector<double>(spec.obs_dim), std::vector<double>(spec.context_dim),
            std::vector<uint8_t>(static_cast<size_t>(spec.image_bytes()))};
  }
};

/// What one step returned besides the observation.
struct StepOutcome {
  double reward = 0.0;     ///< environment reward, unscaled
  bool done = false;       ///< terminal: the learner does not bootstrap
  bool truncated = false;  ///< cut by the horizon or a simulator fault: the learner bootstraps
  /// Why the episode was truncated ("horizon", "simulator_nan", "collision", ...); empty otherwise.
  std::string truncation_reason;
};

/// A task. Not thread-safe; one instance per actor (libsumo allows one simulation per process).
class Environment {
 public:
  virtual ~Environment() = default;

  /// The task's fixed facts.
  virtual const EnvSpec& spec() const = 0;

  /// Starts an episode; the same seed gives the same episode. Evaluation mode (see
  /// SetEvalTarget) is kept across resets.
  virtual void Reset(uint64_t seed, Observation* obs) = 0;

  /// Applies `action` (clipped to the bounds, the clipping counted) for one environment step.
  /// @throws cher::Error when the action has the wrong size or a non-finite value.
  virtual StepOutcome Step(std::span<const double> action, Observation* obs) = 0;

  /// The values named by spec().info_names after the last reset or step.
  virtual std::span<const double> info() const = 0;

  /// Selects evaluation target `index` of spec().eval_targets for the following resets, or the
  /// training distribution with -1. @throws cher::Error for an index out of range.
  virtual void SetEvalTarget(int index) = 0;

  /// Actions clipped to their bounds since construction.
  virtual int64_t clipped_actions() const = 0;

  /// Episodes ended because the simulator failed (NaN state, MuJoCo reset, SUMO error).
  virtual int64_t simulator_faults() const = 0;

  /// Tasks whose observation has an image (spec().image_bytes() > 0): with `on`, the steps that
  /// follow leave Observation::image zero and DrawImage draws it when asked; resets still draw
  /// theirs. A frame costs milliseconds of rendering and a manager reads one a period, so a
  /// rollout asks for those alone. Tasks without an image ignore it.
  virtual void set_images_on_request(bool on) { (void)on; }

  /// Draws the image of the state the last reset or step left into obs->image (tasks with an
  /// image; the others leave obs as it is).
  virtual void DrawImage(Observation* obs) const { (void)obs; }
};

}  // namespace cher::envs
