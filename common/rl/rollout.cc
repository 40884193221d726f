#include "common/rl/rollout.h"

#include <algorithm>
#include <utility>

namespace cher::rl {
void ToFloat(const std::vector<double>& in, std::vector<float>* out) {
  out->resize(in.size());
  std::copy(in.begin(), in.end(), out->begin());
}

EvaluationRollout::EvaluationRollout(envs::Environment* env, ActingPolicy* policy)
    : env_(env),
      policy_(policy),
      obs_(envs::Observation::For(env->spec())),
      next_(envs::Observation::For(env->spec())),
      action_f_(env->spec().action_dim()),
      action_d_(env->spec().action_dim()) {}

RolloutEpisode EvaluationRollout::Run(uint64_t seed, Rng& rng, const Observer& observer) {
  env_->Reset(seed, &obs_);
  policy_->BeginEpisode();
  RolloutEpisode episode;
  for (;;) {
    ToFloat(obs_.worker, &obs_f_);
    ToFloat(obs_.context, &ctx_f_);
    const bool period_start = policy_->Act(obs_f_.data(), ctx_f_.data(), ActMode::kDeterministic,
                                           rng, action_f_.data(), obs_.image.data());
    std::copy(action_f_.begin(), action_f_.end(), action_d_.begin());
    const envs::StepOutcome out = env_->Step(action_d_, &next_);
    if (observer) {
      RolloutStep step;
      step.t = episode.length;
      step.observation = obs_.worker;
      step.next_observation = next_.worker;
      step.goal = policy_->goal();
      step.period_start = period_start;
      step.outcome = &out;
      observer(step);
    }
    ToFloat(next_.worker, &next_f_);
    policy_->Advance(obs_f_.data(), next_f_.data());
    std::swap(obs_, next_);
    episode.ret += out.reward;
    ++episode.length;
    if (out.done || out.truncated) {
      episode.truncated = out.truncated;
      return episode;
    }
  }
}

}  // namespace cher::rl
