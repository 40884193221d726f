// The shared environment conformance suite (tests/common/envs/conformance.h).
#include "tests/common/envs/conformance.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::envs::testing {
namespace {

bool AllFinite(const std::vector<double>& values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

void CheckSpec(const EnvSpec& spec) {
  EXPECT_FALSE(spec.name.empty());
  EXPECT_GT(spec.obs_dim, 0);
  EXPECT_GE(spec.context_dim, 0);
  ASSERT_GT(spec.action_dim(), 0);
  ASSERT_EQ(spec.action_high.size(), spec.action_low.size());
  for (int i = 0; i < spec.action_dim(); ++i) EXPECT_LT(spec.action_low[i], spec.action_high[i]);
  ASSERT_EQ(spec.goal_low.size(), spec.goal_indices.size());
  ASSERT_EQ(spec.goal_high.size(), spec.goal_indices.size());
  for (int i = 0; i < spec.goal_dim(); ++i) {
    EXPECT_GE(spec.goal_indices[i], 0);
    EXPECT_LT(spec.goal_indices[i], spec.obs_dim);
    EXPECT_LT(spec.goal_low[i], spec.goal_high[i]);
  }
  EXPECT_GT(spec.horizon, 0);
  EXPECT_GT(spec.reward_scale, 0.0);
  bool has_success = false;
  for (const auto& name : spec.info_names) has_success |= name == "success";
  EXPECT_TRUE(has_success) << "info_names must include \"success\"";
  // an image is both sizes or neither
  EXPECT_GE(spec.image_height, 0);
  EXPECT_GE(spec.image_width, 0);
  EXPECT_EQ(spec.image_height == 0, spec.image_width == 0);
  for (int i : spec.manager_hidden_obs) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, spec.obs_dim);
  }
}

// A fixed random action sequence within the bounds.
std::vector<std::vector<double>> ActionSequence(const EnvSpec& spec, int steps, uint64_t seed) {
  Rng rng(seed);
  std::vector<std::vector<double>> actions(steps, std::vector<double>(spec.action_dim()));
  for (auto& action : actions) {
    for (int i = 0; i < spec.action_dim(); ++i) {
      action[i] = rng.Uniform(spec.action_low[i], spec.action_high[i]);
    }
  }
  return actions;
}

// Observations, rewards and flags of a rollout; a done/truncated episode is reset with seed + 1.
std::vector<double> Rollout(Environment& env, uint64_t seed,
                            const std::vector<std::vector<double>>& actions) {
  Observation obs = Observation::For(env.spec());
  env.Reset(seed, &obs);
  std::vector<double> trace(obs.worker.begin(), obs.worker.end());
  uint64_t episode_seed = seed;
  for (const auto& action : actions) {
    const StepOutcome out = env.Step(action, &obs);
    trace.insert(trace.end(), obs.worker.begin(), obs.worker.end());
    trace.insert(trace.end(), obs.context.begin(), obs.context.end());
    trace.insert(trace.end(), obs.image.begin(), obs.image.end());
    trace.push_back(out.reward);
    trace.push_back(out.done);
    trace.push_back(out.truncated);
    if (out.done || out.truncated) env.Reset(++episode_seed, &obs);
  }
  return trace;
}

}  // namespace

void RunConformance(const EnvFactory& make, const ConformanceBudget& budget) {
  std::unique_ptr<Environment> env = make();
  ASSERT_NE(env, nullptr);
  const EnvSpec& spec = env->spec();
  CheckSpec(spec);

  // shapes after reset; info sized by its names
  Observation obs = Observation::For(spec);
  env->Reset(1, &obs);
  EXPECT_EQ(obs.worker.size(), static_cast<size_t>(spec.obs_dim));
  EXPECT_EQ(obs.context.size(), static_cast<size_t>(spec.context_dim));
  EXPECT_EQ(obs.image.size(), static_cast<size_t>(spec.image_bytes()));
  EXPECT_EQ(env->info().size(), spec.info_names.size());
  EXPECT_TRUE(AllFinite(obs.worker));
  if (spec.image_bytes() > 0) {
    // an image is drawn: not one flat colour
    EXPECT_NE(std::count(obs.image.begin(), obs.image.end(), obs.image[0]),
              static_cast<std::ptrdiff_t>(obs.image.size()))
        << "the reset's image is one flat value";
  }

  // determinism: same seed and actions give identical trajectories, in one instance and across
  // two; a different seed gives a different one
  const auto actions = ActionSequence(spec, budget.determinism_steps, 99);
  const std::vector<double> first = Rollout(*env, 7, actions);
  EXPECT_EQ(first, Rollout(*env, 7, actions)) << "same instance, same seed";
  std::unique_ptr<Environment> twin = make();
  EXPECT_EQ(first, Rollout(*twin, 7, actions)) << "second instance, same seed";
  EXPECT_NE(first, Rollout(*env, 8, actions)) << "a different seed should change the episode";

  // bad actions: wrong size and NaN are errors; out of range is clipped and counted
  env->Reset(2, &obs);
  std::vector<double> wrong_size(spec.action_dim() + 1, 0.0);
  EXPECT_THROW(env->Step(wrong_size, &obs), Error);
  std::vector<double> nan_action(spec.action_dim(), 0.0);
  nan_action[0] = std::nan("");
  EXPECT_THROW(env->Step(nan_action, &obs), Error);
  std::vector<double> too_big(spec.action_high);
  for (double& a : too_big) a = 10.0 * std::abs(a) + 1.0;
  const int64_t clipped_before = env->clipped_actions();
  env->Step(too_big, &obs);
  EXPECT_GT(env->clipped_actions(), clipped_before);

  // a long random rollout stays finite, ends episodes within the horizon and resets after done
  env->Reset(3, &obs);
  const auto random_actions = ActionSequence(spec, budget.random_steps, 5);
  int episode_length = 0;
  int episodes_ended = 0;
  uint64_t seed = 3;
  for (const auto& action : random_actions) {
    const StepOutcome out = env->Step(action, &obs);
    ++episode_length;
    ASSERT_TRUE(AllFinite(obs.worker))
        << "non-finite observation at episode step " << episode_length;
    ASSERT_TRUE(AllFinite(obs.context));
    ASSERT_TRUE(std::isfinite(out.reward));
    // the bound the report holds critics to (0: not known) holds for every step
    if (spec.reward_bound > 0) {
      EXPECT_LE(std::abs(out.reward), spec.reward_bound)
          << spec.name << " at episode step " << episode_length;
    }
    for (double v : env->info()) ASSERT_TRUE(std::isfinite(v));
    ASSERT_LE(episode_length, spec.horizon);
    if (episode_length == spec.horizon) {
      EXPECT_TRUE(out.done || out.truncated) << "episode did not end at the horizon";
    }
    if (out.truncated) {
      EXPECT_FALSE(out.truncation_reason.empty());
    }
    if (out.done || out.truncated) {
      env->Reset(++seed, &obs);
      episode_length = 0;
      ++episodes_ended;
    }
  }
  if (budget.random_steps >= spec.horizon) {
    EXPECT_GE(episodes_ended, 1);
  }

  // evaluation targets select and reject out-of-range indices
  for (int i = 0; i < static_cast<int>(spec.eval_targets.size()); ++i) {
    env->SetEvalTarget(i);
    env->Reset(4, &obs);
    EXPECT_TRUE(AllFinite(obs.context));
  }
  env->SetEvalTarget(-1);
  EXPECT_THROW(env->SetEvalTarget(static_cast<int>(spec.eval_targets.size())), Error);
}

}  // namespace cher::envs::testing
