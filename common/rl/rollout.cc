#include "common/rl/rollout.h"

#include <algorithm>
#include <utility>

#include "common/util/check.h"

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
      action_d_(env->spec().action_dim()) {
  if (policy->hierarchical()) env->set_images_on_request(true);
}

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
    const bool ended = out.done || out.truncated;
    if (!ended && policy_->hierarchical() && policy_->NextActStartsPeriod()) {
      env_->DrawImage(&next_);
    }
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
    if (ended) {
      episode.truncated = out.truncated;
      return episode;
    }
  }
}

EvaluationResult Evaluate(
    envs::Environment* env, ActingPolicy* policy, int episodes_per_target, Rng& rng,
    const std::function<void(int target, const RolloutEpisode&)>& on_episode) {
  const envs::EnvSpec& spec = env->spec();
  const int success = spec.info_index("success");
  CHER_THROW_UNLESS(success >= 0, "environment ", spec.name, " reports no \"success\" value");
  EvaluationRollout rollout(env, policy);
  const int targets = std::max<int>(1, static_cast<int>(spec.eval_targets.size()));
  EvaluationResult result;
  for (int target = 0; target < targets; ++target) {
    const int target_index = spec.eval_targets.empty() ? -1 : target;
    env->SetEvalTarget(target_index);
    for (int e = 0; e < episodes_per_target; ++e) {
      const RolloutEpisode episode = rollout.Run(rng.NextU64(), rng);
      if (on_episode) on_episode(target_index, episode);
      result.success_rate += env->info()[success];
      result.average_return += episode.ret;
      ++result.episodes;
    }
  }
  env->SetEvalTarget(-1);
  if (result.episodes > 0) {
    result.success_rate /= result.episodes;
    result.average_return /= result.episodes;
  }
  return result;
}

TrainingRollout::TrainingRollout(envs::Environment* env, ActingPolicy* policy,
                                 ChunkBuilder* builder)
    : env_(env),
      policy_(policy),
      builder_(builder),
      obs_(envs::Observation::For(env->spec())),
      next_(envs::Observation::For(env->spec())),
      action_f_(env->spec().action_dim()),
      action_d_(env->spec().action_dim()) {
  if (policy->hierarchical()) env->set_images_on_request(true);
}

TrainingStep TrainingRollout::Step(ActMode mode, Rng& rng) {
  if (needs_reset_) {
    env_->Reset(rng.NextU64(), &obs_);
    policy_->BeginEpisode();
    episode_step_ = 0;
    episode_return_ = 0.0;
    needs_reset_ = false;
  }
  ToFloat(obs_.worker, &obs_f_);
  ToFloat(obs_.context, &ctx_f_);
  const bool period_start =
      policy_->Act(obs_f_.data(), ctx_f_.data(), mode, rng, action_f_.data(), obs_.image.data());
  std::copy(action_f_.begin(), action_f_.end(), action_d_.begin());
  const envs::StepOutcome out = env_->Step(action_d_, &next_);
  // the replay reads a period's first image and its last next image: the next step's when it
  // starts a period, this one's when the episode ends here
  if (policy_->hierarchical() && (out.done || out.truncated || policy_->NextActStartsPeriod())) {
    env_->DrawImage(&next_);
  }
  ToFloat(next_.worker, &next_f_);
  ToFloat(next_.context, &next_ctx_f_);
  episode_return_ += out.reward;

  StepRecord record;
  record.obs = obs_f_.data();
  record.next_obs = next_f_.data();
  record.context = ctx_f_.data();
  record.next_context = next_ctx_f_.data();
  record.goal = policy_->goal().data();
  record.action = action_f_.data();
  record.reward = static_cast<float>(out.reward);
  record.episode_step = episode_step_;
  record.episode_index = episodes_;
  record.period_start = period_start;
  record.subgoal_tested = policy_->subgoal_tested();
  record.done = out.done;
  record.truncated = out.truncated;
  record.info = env_->info().data();
  record.image = obs_.image.data();
  record.next_image = next_.image.data();
  TrainingStep step;
  step.chunk_full = builder_->Add(record);
  step.episode_index = episodes_;
  policy_->Advance(obs_f_.data(), next_f_.data());
  ++episode_step_;
  if (!out.done && !out.truncated) {
    std::swap(obs_, next_);
    return step;
  }
  step.episode_ended = true;
  step.episode.ret = episode_return_;
  step.episode.length = episode_step_;
  step.episode.truncated = out.truncated;
  if (out.truncated) step.truncation_reason = out.truncation_reason;
  ++episodes_;
  needs_reset_ = true;
  return step;
}

}  // namespace cher::rl
