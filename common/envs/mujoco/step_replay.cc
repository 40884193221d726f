#include "common/envs/mujoco/step_replay.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "common/envs/mujoco/mujoco_environment.h"
#include "common/util/rng.h"

namespace cher::envs {

StepReplay::StepReplay(MujocoEnvironment& env, int64_t steps, uint64_t seed)
    : env_(env), raw_(std::make_unique<RawStepper>(env)) {
  const EnvSpec& spec = env_.spec();
  Rng rng(seed);
  Observation obs = Observation::For(spec);
  // record: every episode's seed and initial state, every action and the controls it became
  uint64_t episode_seed = seed;
  bool start = true;
  for (int64_t t = 0; t < steps; ++t) {
    if (start) {
      env_.Reset(++episode_seed, &obs);
      episodes_.push_back({t,
                           episode_seed,
                           {env_.reset_qpos().begin(), env_.reset_qpos().end()},
                           {env_.reset_qvel().begin(), env_.reset_qvel().end()}});
      start = false;
    }
    std::vector<double> action(spec.action_dim());
    for (int i = 0; i < spec.action_dim(); ++i) {
      action[i] = rng.Uniform(spec.action_low[i], spec.action_high[i]);
    }
    const StepOutcome out = env_.Step(action, &obs);
    actions_.push_back(std::move(action));
    ctrls_.emplace_back(env_.ctrl().begin(), env_.ctrl().end());
    start = out.done || out.truncated;
  }
  final_qpos_.assign(env_.qpos().begin(), env_.qpos().end());
}

StepReplay::~StepReplay() = default;

ReplayTimes StepReplay::Time() {
  using Clock = std::chrono::steady_clock;
  ReplayTimes times;
  Observation obs = Observation::For(env_.spec());
  const int64_t n = steps();

  size_t next = 0;
  auto start = Clock::now();
  for (int64_t t = 0; t < n; ++t) {
    if (next < episodes_.size() && episodes_[next].first_step == t) {
      env_.Reset(episodes_[next++].seed, &obs);
    }
    env_.Step(actions_[t], &obs);
  }
  times.env_s = std::chrono::duration<double>(Clock::now() - start).count();
  bool matched = std::equal(final_qpos_.begin(), final_qpos_.end(), env_.qpos().begin());

  next = 0;
  start = Clock::now();
  for (int64_t t = 0; t < n; ++t) {
    if (next < episodes_.size() && episodes_[next].first_step == t) {
      raw_->SetState(episodes_[next].qpos, episodes_[next].qvel);
      ++next;
    }
    raw_->Step(ctrls_[t]);
  }
  times.raw_s = std::chrono::duration<double>(Clock::now() - start).count();
  matched &= std::equal(final_qpos_.begin(), final_qpos_.end(), raw_->qpos().begin());
  matched_ = matched;
  return times;
}

}  // namespace cher::envs
