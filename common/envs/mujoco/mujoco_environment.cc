#include "common/envs/mujoco/mujoco_environment.h"

#include <algorithm>
#include <utility>

#include "common/envs/mujoco/action_clip.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::envs {

MujocoEnvironment::MujocoEnvironment(EnvSpec spec, std::string model_xml, int frame_skip,
                                     std::map<std::string, double> params,
                                     const EnvOptions& options)
    : spec_(std::move(spec)),
      model_xml_(std::move(model_xml)),
      params_(std::move(params)),
      frame_skip_(frame_skip) {
  // options: every params key must be known to this task
  for (const auto& [key, value] : options.params) {
    if (params_.count(key) == 0) {
      std::string known;
      for (const auto& [known_key, default_value] : params_) {
        known += (known.empty() ? "" : ", ") + known_key;
      }
      CHER_THROW_UNLESS(false, spec_.name, ": unknown option '", key,
                        "'; known: ", known.empty() ? "(none)" : known);
    }
    params_[key] = value;
  }
  if (options.horizon) {
    CHER_THROW_UNLESS(*options.horizon > 0, spec_.name, ": horizon must be positive, got ",
                      *options.horizon);
    spec_.horizon = *options.horizon;
  }
  if (options.reward_scale) {
    CHER_THROW_UNLESS(*options.reward_scale > 0.0, spec_.name,
                      ": reward scale must be positive, got ", *options.reward_scale);
    spec_.reward_scale = *options.reward_scale;
  }
  sim_ = std::make_unique<internal::MujocoSim>(model_xml_, spec_.name);
  CHER_DEMAND(sim_->model()->nu == spec_.action_dim());
  info_.assign(spec_.info_names.size(), 0.0);
  const auto success = std::find(spec_.info_names.begin(), spec_.info_names.end(), "success");
  CHER_DEMAND(success != spec_.info_names.end());
  success_index_ = static_cast<int>(success - spec_.info_names.begin());
  clipped_action_.assign(spec_.action_dim(), 0.0);
}

MujocoEnvironment::~MujocoEnvironment() = default;

namespace {

void CheckObservationSize(const EnvSpec& spec, const Observation* obs) {
  CHER_THROW_UNLESS(obs->worker.size() == static_cast<size_t>(spec.obs_dim) &&
                        obs->context.size() == static_cast<size_t>(spec.context_dim) &&
                        obs->image.size() == static_cast<size_t>(spec.image_bytes()),
                    spec.name, ": observation buffers hold ", obs->worker.size(), " + ",
                    obs->context.size(), " values and ", obs->image.size(),
                    " image bytes, expected ", spec.obs_dim, " + ", spec.context_dim, " and ",
                    spec.image_bytes(), " (use Observation::For(spec))");
}

}  // namespace

void MujocoEnvironment::Reset(uint64_t seed, Observation* obs) {
  CheckObservationSize(spec_, obs);
  Rng rng(seed);
  sim_->ResetData();
  ResetTask(rng);
  reset_qpos_.assign(sim_->data()->qpos, sim_->data()->qpos + sim_->model()->nq);
  reset_qvel_.assign(sim_->data()->qvel, sim_->data()->qvel + sim_->model()->nv);
  const char* fault = sim_->Forward();
  CHER_THROW_UNLESS(fault == nullptr, spec_.name, ": the initial state failed (", fault,
                    "): ", sim_->last_message());
  elapsed_steps_ = 0;
  UpdateInfo();
  WriteObservation(obs);
}

StepOutcome MujocoEnvironment::Step(std::span<const double> action, Observation* obs) {
  CheckObservationSize(spec_, obs);
  if (ClipAction(spec_.name.c_str(), action, spec_.action_low, spec_.action_high,
                 clipped_action_)) {
    ++clipped_actions_;
  }
  SetControls(clipped_action_);
  StepOutcome out;
  const char* fault = sim_->Step(frame_skip_, contact_forces_);
  ++elapsed_steps_;
  if (fault != nullptr) {
    // the simulator has been reset to a sound state; the episode ends here without reward
    ++simulator_faults_;
    out.truncated = true;
    out.truncation_reason = fault;
    UpdateInfo();
    info_[success_index_] = 0.0;  // the reset state says nothing about this episode
    WriteObservation(obs);
    return out;
  }
  EvaluateStep(&out);
  if (!out.done && elapsed_steps_ >= spec_.horizon) {
    out.truncated = true;
    out.truncation_reason = "horizon";
  }
  WriteObservation(obs);
  return out;
}

void MujocoEnvironment::SetEvalTarget(int index) {
  const int n = static_cast<int>(spec_.eval_targets.size());
  CHER_THROW_UNLESS(index >= -1 && index < n, spec_.name, ": evaluation target ", index,
                    " out of range; expected -1 (training) or 0..", n - 1);
  eval_index_ = index;
}

std::span<const double> MujocoEnvironment::qpos() const {
  return {sim_->data()->qpos, static_cast<size_t>(sim_->model()->nq)};
}

std::span<const double> MujocoEnvironment::qvel() const {
  return {sim_->data()->qvel, static_cast<size_t>(sim_->model()->nv)};
}

std::span<const double> MujocoEnvironment::ctrl() const {
  return {sim_->data()->ctrl, static_cast<size_t>(sim_->model()->nu)};
}

void MujocoEnvironment::SetStateForTest(std::span<const double> qpos, std::span<const double> qvel,
                                        Observation* obs) {
  CheckObservationSize(spec_, obs);
  const mjModel* m = sim_->model();
  mjData* d = sim_->data();
  CHER_THROW_UNLESS(qpos.size() == static_cast<size_t>(m->nq), "qpos has ", qpos.size(),
                    " values, expected ", m->nq);
  CHER_THROW_UNLESS(qvel.size() == static_cast<size_t>(m->nv), "qvel has ", qvel.size(),
                    " values, expected ", m->nv);
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = qpos[i];
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = qvel[i];
  const char* fault = sim_->Forward();
  CHER_THROW_UNLESS(fault == nullptr, spec_.name, ": the test state failed (", fault, ")");
  UpdateInfo();
  WriteObservation(obs);
}

std::vector<WallBox> MujocoEnvironment::WallBoxes() const {
  const mjModel* m = sim_->model();
  std::vector<WallBox> walls;
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] != 0 || m->geom_type[g] != mjGEOM_BOX) continue;
    const double* p = m->geom_pos + 3 * g;
    const double* size = m->geom_size + 3 * g;
    const float* rgba = m->geom_rgba + 4 * g;
    walls.push_back({p[0], p[1], size[0], size[1], {rgba[0], rgba[1], rgba[2], rgba[3]}});
  }
  return walls;
}

}  // namespace cher::envs
