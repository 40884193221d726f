#include "actor/final_eval.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "actor/checkpointed_policy.h"
#include "common/envs/registry.h"
#include "common/rl/policy.h"
#include "common/rl/policy_file.h"
#include "common/rl/rollout.h"
#include "common/util/atomic_file.h"
#include "common/util/check.h"
#include "common/util/csv.h"
#include "common/util/rng.h"

namespace cher::actor {

void WriteFinalEval(const FinalEvalOptions& options) {
  CHER_THROW_UNLESS(options.episodes >= 1, "--episodes must be at least 1, got ", options.episodes);
  CHER_THROW_UNLESS(!options.out.empty(), "--final-eval needs --out FILE.csv");
  // the kept policy itself, never a checkpoint: what is evaluated is what the run keeps
  const std::string path =
      std::filesystem::is_directory(options.policy)
          ? (std::filesystem::path(options.policy) / rl::kPolicyFileName).string()
          : options.policy;
  CHER_THROW_UNLESS(std::filesystem::is_regular_file(path), path,
                    " does not exist: a run keeps its policy once it finishes");
  const RunPolicy run = LoadRunPolicy(path, "");
  const config::RunConfig& config = run.config;
  envs::EnvOptions env_options = config.env;
  if (options.as_human) {
    CHER_THROW_UNLESS(config.run.env == "ring" || config.run.env == "highway",
                      "--as-human is the traffic tasks' all-human reference; ", config.run.env,
                      " has no human drivers");
    env_options.params["controlled_as_human"] = 1;
  }
  auto env = envs::MakeEnvironment(config.run.env, env_options);
  const envs::EnvSpec& spec = env->spec();
  rl::ActingPolicy policy(config.algo, config::TaskOf(config), config.exploration);
  policy.SetWeights(run.policy.weights);
  rl::EvaluationRollout rollout(env.get(), &policy);

  const int success = spec.info_index("success");
  std::vector<std::string> columns = {"episode_set", "policy_steps", "target",       "target_x",
                                      "target_y",    "episode",      "episode_seed", "return",
                                      "length",      "success"};
  for (size_t i = 0; i < spec.info_names.size(); ++i) {
    if (static_cast<int>(i) != success) columns.push_back(spec.info_names[i]);
  }
  std::string text;
  auto add_line = [&text](const std::vector<std::string>& cells) {
    for (size_t i = 0; i < cells.size(); ++i) text += (i ? "," : "") + cells[i];
    text += "\n";
  };
  add_line(columns);
  Rng seeds(kCommonEpisodesSeed, kCommonEpisodesStream);
  Rng unused(kCommonEpisodesSeed, kCommonEpisodesStream + 1);  // deterministic acting draws none
  const int targets = std::max<int>(1, static_cast<int>(spec.eval_targets.size()));
  double success_sum = 0.0, return_sum = 0.0;
  for (int t = 0; t < targets; ++t) {
    const int target = spec.eval_targets.empty() ? -1 : t;
    env->SetEvalTarget(target);
    for (int e = 0; e < options.episodes; ++e) {
      const uint64_t seed = seeds.NextU64();
      const rl::RolloutEpisode episode = rollout.Run(seed, unused);
      const auto info = env->info();
      const double won = success >= 0 ? info[success] : 0.0;
      std::vector<std::string> row = {kCommonEpisodesName,
                                      Cell(run.policy.steps),
                                      Cell(int64_t{target}),
                                      target >= 0 ? Cell(spec.eval_targets[t][0]) : "",
                                      target >= 0 ? Cell(spec.eval_targets[t][1]) : "",
                                      Cell(int64_t{e}),
                                      std::to_string(seed),
                                      Cell(episode.ret),
                                      Cell(int64_t{episode.length}),
                                      success >= 0 ? Cell(won) : ""};
      for (size_t i = 0; i < spec.info_names.size(); ++i) {
        if (static_cast<int>(i) != success) row.push_back(Cell(info[i]));
      }
      add_line(row);
      success_sum += won;
      return_sum += episode.ret;
    }
  }
  env->SetEvalTarget(-1);
  WriteFileAtomically(options.out, text);
  const int total = targets * options.episodes;
  std::printf("%s: %d episodes of %s (%d per target) %s: success %.3f, return %.3f\n",
              options.out.c_str(), total, kCommonEpisodesName, options.episodes,
              options.as_human ? "driven all human"
                               : ("at step " + std::to_string(run.policy.steps)).c_str(),
              success_sum / total, return_sum / total);
}

}  // namespace cher::actor
