#include "common/envs/mujoco/raw_stepper.h"

#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "common/util/check.h"

namespace cher::envs {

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

void RawStepper::SetState(std::span<const double> qpos, std::span<const double> qvel) {
  const mjModel* m = sim_->model();
  mjData* d = sim_->data();
  CHER_DEMAND(qpos.size() == static_cast<size_t>(m->nq) &&
              qvel.size() == static_cast<size_t>(m->nv));
  mj_resetData(m, d);
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = qpos[i];
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = qvel[i];
  mj_forward(m, d);
}

std::span<const double> RawStepper::qpos() const {
  return {sim_->data()->qpos, static_cast<size_t>(sim_->model()->nq)};
}

void RawStepper::Step(std::span<const double> ctrl) {
  const mjModel* m = sim_->model();
  mjData* d = sim_->data();
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = ctrl[i];
  for (int i = 0; i < frame_skip_; ++i) mj_step(m, d);
}

}  // namespace cher::envs
