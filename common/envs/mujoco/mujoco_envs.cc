#include "common/envs/mujoco/mujoco_envs.h"

#include "common/envs/mujoco/ant_env.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "common/envs/mujoco/point_maze_env.h"
#include "common/util/check.h"

namespace cher::envs {

std::unique_ptr<Environment> MakePointMaze(const EnvOptions& options) {
  return std::make_unique<PointMazeEnv>(options);
}

std::unique_ptr<Environment> MakeAntMaze(const EnvOptions& options) {
  return std::make_unique<AntEnv>(AntTask::kMaze, options);
}

std::unique_ptr<Environment> MakeAntFourRooms(const EnvOptions& options) {
  return std::make_unique<AntEnv>(AntTask::kFourRooms, options);
}

std::unique_ptr<Environment> MakeAntGather(const EnvOptions& options) {
  return std::make_unique<AntEnv>(AntTask::kGather, options);
}

RawStepper::RawStepper(const MujocoEnvironment& env)
    : sim_(std::make_unique<internal::MujocoSim>(env.model_xml(), env.spec().name + " (raw)")),
      frame_skip_(env.frame_skip()) {}

RawStepper::~RawStepper() = default;

int RawStepper::ctrl_dim() const { return sim_->model()->nu; }

std::pair<double, double> RawStepper::ctrl_range(int i) const {
  CHER_THROW_UNLESS(i >= 0 && i < ctrl_dim(), "actuator ", i, " out of range 0..", ctrl_dim() - 1);
  return {sim_->model()->actuator_ctrlrange[2 * i], sim_->model()->actuator_ctrlrange[2 * i + 1]};
}

void RawStepper::Reset() {
  mj_resetData(sim_->model(), sim_->data());
  mj_forward(sim_->model(), sim_->data());
}

void RawStepper::Step(std::span<const double> ctrl) {
  const mjModel* m = sim_->model();
  mjData* d = sim_->data();
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = ctrl[i];
  for (int i = 0; i < frame_skip_; ++i) mj_step(m, d);
}

}  // namespace cher::envs
