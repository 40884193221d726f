// cher-ring-baselines: the Ring Road's reference policies evaluated on exactly the episodes a
// run's eval actor uses (reset seeds drawn from Rng(run seed, rl::kEvalStream), in order), so a
// trained policy's eval.csv rows can be set beside them row for row.
//
//   cher-ring-baselines [--seed S] [--evaluations N] [--episodes E] [--warmup W]
//
// Prints CSV: evaluation (1-based, as eval.csv's rows), policy, average_return and the means of
// episode_speed_mean_mps, episode_speed_std_mps and safety_interventions. Policies: all-human
// (the controlled vehicle drives by IDM + noise), constant-4mps (a proportional controller
// holding 4 m/s, ±0.5 m/s²) and full-acceleration (+0.5 m/s² always: what a policy saturated at
// its upper bound does).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/envs/traffic/ring_road_env.h"
#include "common/rl/policy.h"
#include "common/util/process.h"
#include "common/util/rng.h"

namespace {

using cher::envs::EnvOptions;
using cher::envs::Observation;
using cher::envs::traffic::RingRoadEnv;

struct Policy {
  std::string name;
  bool as_human;
  std::function<double(const Observation&)> act;
};

int Index(const RingRoadEnv& env, const std::string& name) {
  const auto& names = env.spec().info_names;
  return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Ring Road reference policies on a run's evaluation episodes"};
  uint64_t seed = 0;
  int evaluations = 10;
  int episodes = 5;
  int warmup = -1;
  app.add_option("--seed", seed, "the run's seed (run.seed)");
  app.add_option("--evaluations", evaluations, "evaluations to reproduce")
      ->check(CLI::Range(1, 1000));
  app.add_option("--episodes", episodes, "episodes per evaluation (eval.episodes)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--warmup", warmup, "warm-up steps (default: the environment's)");
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<Policy> policies = {
        {"all-human", true, [](const Observation&) { return 0.0; }},
        {"constant-4mps", false,
         [](const Observation& o) { return std::clamp(0.5 * (4.0 - o.worker[0]), -0.5, 0.5); }},
        {"full-acceleration", false, [](const Observation&) { return 0.5; }},
    };
    std::printf(
        "evaluation,policy,average_return,episode_speed_mean_mps,episode_speed_std_mps,"
        "safety_interventions\n");
    for (const Policy& policy : policies) {
      EnvOptions options;
      options.params["controlled_as_human"] = policy.as_human ? 1.0 : 0.0;
      if (warmup >= 0) options.params["warmup_steps"] = warmup;
      RingRoadEnv env(options);
      const int mean_i = Index(env, "episode_speed_mean_mps");
      const int std_i = Index(env, "episode_speed_std_mps");
      const int interventions_i = Index(env, "safety_interventions");
      cher::Rng rng(seed, cher::rl::kEvalStream);
      Observation obs = Observation::For(env.spec());
      for (int e = 1; e <= evaluations; ++e) {
        double ret = 0, speed = 0, spread = 0, interventions = 0;
        for (int k = 0; k < episodes; ++k) {
          env.Reset(rng.NextU64(), &obs);
          for (;;) {
            const double a = policy.act(obs);
            const cher::envs::StepOutcome out = env.Step({&a, 1}, &obs);
            ret += out.reward;
            if (out.done || out.truncated) break;
          }
          speed += env.info()[mean_i];
          spread += env.info()[std_i];
          interventions += env.info()[interventions_i];
        }
        std::printf("%d,%s,%.4f,%.4f,%.4f,%.1f\n", e, policy.name.c_str(), ret / episodes,
                    speed / episodes, spread / episodes, interventions / episodes);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-ring-baselines: %s\n", e.what());
    return cher::kExitFailure;
  }
  return 0;
}
