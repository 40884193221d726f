#include "common/rl/config.h"

#include <cmath>

#include "common/util/check.h"

namespace cher::rl {

Algo ParseAlgo(const std::string& name) {
  if (name == "td3") return Algo::kTd3;
  if (name == "hrl") return Algo::kHrl;
  if (name == "cher") return Algo::kCher;
  if (name == "hiro") return Algo::kHiro;
  if (name == "hac") return Algo::kHac;
  CHER_THROW_UNLESS(false, "unknown algorithm '", name, "'; known: td3, hrl, cher, hiro, hac");
  return Algo::kCher;
}

const char* AlgoName(Algo algo) {
  switch (algo) {
    case Algo::kTd3:
      return "td3";
    case Algo::kHrl:
      return "hrl";
    case Algo::kCher:
      return "cher";
    case Algo::kHiro:
      return "hiro";
    case Algo::kHac:
      return "hac";
  }
  return "?";
}

CooperativeGradientForm ParseCgForm(const std::string& name) {
  if (name == "paper") return CooperativeGradientForm::kPaper;
  if (name == "code") return CooperativeGradientForm::kCode;
  CHER_THROW_UNLESS(false, "unknown cg_form '", name, "'; known: paper, code");
  return CooperativeGradientForm::kPaper;
}

const char* CgFormName(CooperativeGradientForm form) {
  return form == CooperativeGradientForm::kPaper ? "paper" : "code";
}

void RlConfig::Validate() const {
  CHER_THROW_UNLESS(meta_period >= 1, "meta_period must be at least 1, got ", meta_period);
  CHER_THROW_UNLESS(batch_size >= 1, "batch_size must be at least 1, got ", batch_size);
  CHER_THROW_UNLESS(buffer_transitions >= meta_period, "buffer_transitions (", buffer_transitions,
                    ") must hold at least one meta-period of ", meta_period);
  CHER_THROW_UNLESS(learning_starts >= 0, "learning_starts must be >= 0, got ", learning_starts);
  CHER_THROW_UNLESS(updates_per_step > 0, "updates_per_step must be positive, got ",
                    updates_per_step);
  CHER_THROW_UNLESS(
      worker_actor_every >= 1 && manager_critic_every >= 1 && manager_actor_every >= 1,
      "update periods must be at least 1");
  CHER_THROW_UNLESS(reward_scale > 0, "reward_scale must be positive, got ", reward_scale);
  CHER_THROW_UNLESS(std::isfinite(lambda) && lambda >= 0 && lambda <= kMaxLambda,
                    "lambda must be finite in [0, ", kMaxLambda, "], got ", lambda);
  CHER_THROW_UNLESS(!delta || std::isfinite(*delta), "delta must be finite, got ", *delta);
  CHER_THROW_UNLESS(std::isfinite(lambda_log_init) && std::abs(lambda_log_init) <= 50,
                    "lambda_log_init must be finite in [-50, 50], got ", lambda_log_init);
  CHER_THROW_UNLESS(std::isfinite(lambda_lr) && lambda_lr > 0 && lambda_lr <= 1,
                    "lambda_lr must be in (0, 1], got ", lambda_lr);
  CHER_THROW_UNLESS(std::isfinite(reward_scale), "reward_scale must be finite, got ", reward_scale);
  CHER_THROW_UNLESS(hiro_candidates >= 2,
                    "hiro_candidates must be at least 2 (the original goal "
                    "and s_{t+k} - s_t), got ",
                    hiro_candidates);
  CHER_THROW_UNLESS(hiro_action_noise > 0, "hiro_action_noise must be positive, got ",
                    hiro_action_noise);
  CHER_THROW_UNLESS(hac_test_rate >= 0 && hac_test_rate <= 1,
                    "hac_test_rate must be in [0, 1], got ", hac_test_rate);
  CHER_THROW_UNLESS(hac_threshold > 0, "hac_threshold must be positive, got ", hac_threshold);
  CHER_THROW_UNLESS(hac_hindsight_goal_fraction >= 0 && hac_hindsight_goal_fraction <= 1,
                    "hac_hindsight_goal_fraction must be in [0, 1], got ",
                    hac_hindsight_goal_fraction);
  for (const Td3Config* level : {&worker, &manager}) {
    CHER_THROW_UNLESS(level->gamma > 0 && level->gamma <= 1, "gamma must be in (0, 1], got ",
                      level->gamma);
    CHER_THROW_UNLESS(level->tau > 0 && level->tau <= 1, "tau must be in (0, 1], got ", level->tau);
    CHER_THROW_UNLESS(level->actor_lr > 0 && level->actor_lr <= 1 && level->critic_lr > 0 &&
                          level->critic_lr <= 1,
                      "learning rates must be in (0, 1], got actor_lr ", level->actor_lr,
                      " and critic_lr ", level->critic_lr);
    CHER_THROW_UNLESS(!level->hidden.empty(), "a network needs at least one hidden layer");
  }
}

}  // namespace cher::rl
