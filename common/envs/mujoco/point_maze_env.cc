#include "common/envs/mujoco/point_maze_env.h"

#include <cmath>

#include "common/envs/mujoco/maze_layout.h"
#include "common/envs/mujoco/model_xml.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::envs {
namespace {

constexpr double kTimestep = 0.05;
constexpr int kFrameSkip = 2;
constexpr double kResetNoise = 0.1;
enum Info { kSuccess, kDistance };

EnvSpec PointSpec() {
  EnvSpec spec;
  spec.name = "point-maze";
  spec.obs_dim = 4;
  spec.context_dim = 2;
  spec.action_low = {-1.0, -1.0};
  spec.action_high = {1.0, 1.0};
  spec.goal_indices = {0, 1};
  spec.goal_low = {-4.0, -4.0};
  spec.goal_high = {4.0, 4.0};
  spec.goal_mode = GoalMode::kRelative;
  spec.horizon = 50;
  spec.reward_scale = 1.0;
  spec.default_lambda = 0.005;
  spec.reward_bound = MazeLayout::UMaze(PointMazeEnv::kBlockSize).Diagonal();
  spec.info_names = {"success", "distance"};
  spec.eval_extras = {"distance"};
  spec.eval_targets = {{4, 0}, {4, 4}, {0, 4}};
  return spec;
}

}  // namespace

PointMazeEnv::PointMazeEnv(const EnvOptions& options)
    : MujocoEnvironment(
          PointSpec(),
          PointXml(MazeLayout::UMaze(kBlockSize).WallBoxes(), kRadius, kMaxSpeed, kTimestep),
          kFrameSkip, {{"success_radius", 1.0}}, options),
      success_radius_(param("success_radius")) {
  CHER_THROW_UNLESS(success_radius_ > 0.0, "point-maze: success_radius must be positive, got ",
                    success_radius_);
}

void PointMazeEnv::ResetTask(Rng& rng) {
  mjData* d = sim().data();
  d->qpos[0] = rng.Uniform(-kResetNoise, kResetNoise);
  d->qpos[1] = rng.Uniform(-kResetNoise, kResetNoise);
  if (eval_index() >= 0) {
    target_ = {spec_.eval_targets[eval_index()][0], spec_.eval_targets[eval_index()][1]};
  } else {
    target_ = {rng.Uniform(-1.0, 5.0), rng.Uniform(-1.0, 5.0)};
  }
}

void PointMazeEnv::SetControls(std::span<const double> action) {
  mjData* d = sim().data();
  d->ctrl[0] = kMaxSpeed * action[0];
  d->ctrl[1] = kMaxSpeed * action[1];
}

void PointMazeEnv::EvaluateStep(StepOutcome* out) {
  UpdateInfo();
  out->reward = -info_[kDistance];
}

void PointMazeEnv::UpdateInfo() {
  const double* qpos = sim().data()->qpos;
  const double distance = std::hypot(qpos[0] - target_[0], qpos[1] - target_[1]);
  info_[kDistance] = distance;
  info_[kSuccess] = distance <= success_radius_ ? 1.0 : 0.0;
}

void PointMazeEnv::WriteObservation(Observation* obs) const {
  const mjData* d = sim().data();
  obs->worker[0] = d->qpos[0];
  obs->worker[1] = d->qpos[1];
  obs->worker[2] = d->qvel[0];
  obs->worker[3] = d->qvel[1];
  obs->context[0] = target_[0];
  obs->context[1] = target_[1];
}

}  // namespace cher::envs
