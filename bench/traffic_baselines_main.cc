// cher-traffic-baselines: the traffic tasks' reference policies evaluated on exactly the
// episodes a run's eval actor uses (reset seeds drawn from Rng(run seed, rl::kEvalStream), in
// order), so a trained policy's eval.csv rows can be set beside them row for row.
//
//   cher-traffic-baselines [--env ring|highway] [--seed S] [--evaluations N] [--episodes E]
//                          [--warmup W]
//
// Prints CSV: evaluation (1-based, as eval.csv's rows), policy, average_return and the means of
// episode_speed_mean_mps, episode_speed_std_mps and safety_interventions. Policies, the same for
// every controlled vehicle (each highway slot): all-human (it drives by IDM + noise), and
// constant commands, full acceleration and what a policy saturated at either bound does. The
// ring adds a proportional controller holding 4 m/s (±0.5 m/s²); the highway a constant 0 and
// full braking.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/envs/registry.h"
#include "common/rl/policy.h"
#include "common/util/process.h"
#include "common/util/rng.h"

namespace {

using cher::envs::Environment;
using cher::envs::EnvOptions;
using cher::envs::Observation;

// A reference policy: the one command every controlled vehicle gets, from the observation.
struct Policy {
  std::string name;
  bool as_human;
  std::function<double(const Observation&)> act;
};

int Index(const Environment& env, const std::string& name) {
  const auto& names = env.spec().info_names;
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::runtime_error("the task reports no " + name);
  return static_cast<int>(it - names.begin());
}

std::vector<Policy> PoliciesOf(const std::string& env, double max_accel) {
  const auto constant = [](double a) { return [a](const Observation&) { return a; }; };
  if (env == "ring") {
    return {
        {"all-human", true, constant(0.0)},
        {"constant-4mps", false,
         [](const Observation& o) { return std::clamp(0.5 * (4.0 - o.worker[0]), -0.5, 0.5); }},
        {"full-acceleration", false, constant(max_accel)},
    };
  }
  return {
      {"all-human", true, constant(0.0)},
      {"constant-0", false, constant(0.0)},
      {"full-acceleration", false, constant(max_accel)},
      {"full-braking", false, constant(-max_accel)},
  };
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"the traffic tasks' reference policies on a run's evaluation episodes"};
  std::string env_name = "ring";
  uint64_t seed = 0;
  int evaluations = 10;
  int episodes = 5;
  int warmup = -1;
  app.add_option("--env", env_name, "the task (run.env)")
      ->check(CLI::IsMember({"ring", "highway"}));
  app.add_option("--seed", seed, "the run's seed (run.seed)");
  app.add_option("--evaluations", evaluations, "evaluations to reproduce")
      ->check(CLI::Range(1, 1000));
  app.add_option("--episodes", episodes, "episodes per evaluation (eval.episodes)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--warmup", warmup, "warm-up steps (default: the environment's)");
  CLI11_PARSE(app, argc, argv);
  try {
    std::printf(
        "evaluation,policy,average_return,episode_speed_mean_mps,episode_speed_std_mps,"
        "safety_interventions\n");
    const double max_accel =
        cher::envs::MakeEnvironment(env_name, EnvOptions{})->spec().action_high[0];
    for (const Policy& policy : PoliciesOf(env_name, max_accel)) {
      EnvOptions options;
      options.params["controlled_as_human"] = policy.as_human ? 1.0 : 0.0;
      if (warmup >= 0) options.params["warmup_steps"] = warmup;
      const std::unique_ptr<Environment> env = cher::envs::MakeEnvironment(env_name, options);
      const int mean_i = Index(*env, "episode_speed_mean_mps");
      const int std_i = Index(*env, "episode_speed_std_mps");
      const int interventions_i = Index(*env, "safety_interventions");
      std::vector<double> action(env->spec().action_dim());
      cher::Rng rng(seed, cher::rl::kEvalStream);
      Observation obs = Observation::For(env->spec());
      for (int e = 1; e <= evaluations; ++e) {
        double ret = 0, speed = 0, spread = 0, interventions = 0;
        for (int k = 0; k < episodes; ++k) {
          env->Reset(rng.NextU64(), &obs);
          for (;;) {
            std::fill(action.begin(), action.end(), policy.act(obs));
            const cher::envs::StepOutcome out = env->Step(action, &obs);
            ret += out.reward;
            if (out.done || out.truncated) break;
          }
          speed += env->info()[mean_i];
          spread += env->info()[std_i];
          interventions += env->info()[interventions_i];
        }
        std::printf("%d,%s,%.4f,%.4f,%.4f,%.1f\n", e, policy.name.c_str(), ret / episodes,
                    speed / episodes, spread / episodes, interventions / episodes);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-traffic-baselines: %s\n", e.what());
    return cher::kExitFailure;
  }
  return 0;
}
