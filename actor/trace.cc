#include "actor/trace.h"

#include "actor/checkpointed_policy.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config/run_config.h"
#include "common/envs/mujoco/ant_env.h"
#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/registry.h"
#include "common/envs/traffic/highway_env.h"
#include "common/envs/traffic/ring_road_env.h"
#include "common/envs/traffic/space_time_recorder.h"
#include "common/envs/traffic/traffic_environment.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy.h"
#include "common/rl/rollout.h"
#include "common/util/atomic_file.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"
#include "common/util/rng.h"

namespace cher::actor {
namespace {
namespace fs = std::filesystem;

std::string Number(double v) {
  if (!std::isfinite(v)) return "nan";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

// the walls, evaluation targets and (Gather) objects of the episode that `seed` starts
std::string LayoutCsv(envs::MujocoEnvironment* env, uint64_t seed) {
  std::ostringstream csv;
  csv << "kind,x0,y0,x1,y1\n";
  for (const envs::WallBox& w : env->WallBoxes()) {
    csv << "wall," << Number(w.x - w.half_x) << "," << Number(w.y - w.half_y) << ","
        << Number(w.x + w.half_x) << "," << Number(w.y + w.half_y) << "\n";
  }
  for (const auto& t : env->spec().eval_targets) {
    csv << "target," << Number(t[0]) << "," << Number(t[1]) << "," << Number(t[0]) << ","
        << Number(t[1]) << "\n";
  }
  if (auto* ant = dynamic_cast<envs::AntEnv*>(env)) {
    envs::Observation obs = envs::Observation::For(env->spec());
    env->Reset(seed, &obs);
    for (const auto& o : ant->objects()) {
      csv << (o.apple ? "apple," : "bomb,") << Number(o.x) << "," << Number(o.y) << ","
          << Number(o.x) << "," << Number(o.y) << "\n";
    }
  }
  return csv.str();
}

nlohmann::json EpisodeJson(const std::string& file, int target, uint64_t seed,
                           const rl::RolloutEpisode& episode, const envs::Environment& env) {
  nlohmann::json j = {
      {"file", file},          {"target", target},         {"seed", seed},
      {"return", episode.ret}, {"length", episode.length}, {"truncated", episode.truncated}};
  const envs::EnvSpec& spec = env.spec();
  for (size_t i = 0; i < spec.info_names.size(); ++i) {
    j["info"][spec.info_names[i]] = env.info()[i];
  }
  return j;
}

// the agent's path and the manager's goals in the plane, one episode per evaluation target
void TraceMujoco(const config::RunConfig& config, const rl::TaskSpec& task,
                 const CheckpointedPolicy& loaded, const fs::path& out, nlohmann::json* summary) {
  auto env = envs::MakeEnvironment(config.run.env, config.env);
  auto* mujoco = dynamic_cast<envs::MujocoEnvironment*>(env.get());
  CHER_THROW_UNLESS(mujoco != nullptr, config.run.env, " is not a MuJoCo task");
  const envs::EnvSpec& spec = env->spec();
  CHER_THROW_UNLESS(spec.goal_dim() == 0 || spec.goal_dim() >= 2, config.run.env, ": a goal of ",
                    spec.goal_dim(), " values has no place in the plane");
  rl::ActingPolicy policy(config.algo, task, config.exploration);
  policy.SetWeights(loaded.weights);
  rl::EvaluationRollout rollout(env.get(), &policy);
  Rng rng(config.run.seed, rl::kEvalStream);
  const int targets = std::max<int>(1, static_cast<int>(spec.eval_targets.size()));
  const bool relative = spec.goal_mode == envs::GoalMode::kRelative;
  for (int target = 0; target < targets; ++target) {
    env->SetEvalTarget(spec.eval_targets.empty() ? -1 : target);
    // the seeds the run's evaluation draws, in its order; the first of each target is traced
    const uint64_t seed = rng.NextU64();
    for (int e = 1; e < config.eval.episodes; ++e) rng.NextU64();
    if (target == 0) {
      WriteFileAtomically((out / "layout.csv").string(), LayoutCsv(mujoco, seed));
      std::printf("%s\n", (out / "layout.csv").c_str());
    }
    std::ostringstream csv;
    csv << "t,x,y,goal_x,goal_y,period_start,reward\n";
    const int gx = spec.goal_dim() ? spec.goal_indices[0] : 0;
    const int gy = spec.goal_dim() ? spec.goal_indices[1] : 1;
    // how far each period ended from the goal its manager set (in the plane): the paper's "goals
    // that more closely match the agent's trajectory", as a number
    double period_goal_x = NAN, period_goal_y = NAN, end_x = NAN, end_y = NAN, miss_sum = 0.0;
    int periods = 0;
    auto close_period = [&] {
      if (std::isnan(period_goal_x)) return;
      miss_sum += std::hypot(period_goal_x - end_x, period_goal_y - end_y);
      ++periods;
    };
    const rl::RolloutEpisode episode = rollout.Run(seed, rng, [&](const rl::RolloutStep& s) {
      const double x = s.observation[gx], y = s.observation[gy];
      double goal_x = NAN, goal_y = NAN;
      if (s.goal.size() >= 2) {
        goal_x = s.goal[0] + (relative ? x : 0.0);
        goal_y = s.goal[1] + (relative ? y : 0.0);
        if (s.period_start) {
          close_period();
          period_goal_x = goal_x;
          period_goal_y = goal_y;
        }
        end_x = s.next_observation[gx];
        end_y = s.next_observation[gy];
      }
      csv << s.t << "," << Number(x) << "," << Number(y) << "," << Number(goal_x) << ","
          << Number(goal_y) << "," << (s.period_start ? 1 : 0) << "," << Number(s.outcome->reward)
          << "\n";
    });
    const std::string name =
        spec.eval_targets.empty() ? "final.csv" : "final-target" + std::to_string(target) + ".csv";
    WriteFileAtomically((out / name).string(), csv.str());
    std::printf("%s: return %.3f, %d steps%s\n", (out / name).c_str(), episode.ret, episode.length,
                spec.info_index("success") >= 0 && spec.has_success
                    ? (env->info()[spec.info_index("success")] > 0 ? ", success" : ", no success")
                    : "");
    close_period();
    nlohmann::json j =
        EpisodeJson(name, spec.eval_targets.empty() ? -1 : target, seed, episode, *env);
    if (periods > 0) {
      j["end"] = {end_x, end_y};  // where the last step left the agent (the CSV's rows are before)
      j["periods"] = periods;
      j["goal_miss_mean"] = miss_sum / periods;  // mean distance, period end to its goal
    }
    (*summary)["episodes"].push_back(j);
  }
}

// SUMO steps per environment step: the highway's action holds for several, the ring's for one
int SumoStepsPerStep(const envs::Environment& env) {
  if (const auto* highway = dynamic_cast<const envs::traffic::HighwayEnv*>(&env)) {
    return highway->config().sims_per_step;
  }
  CHER_DEMAND(dynamic_cast<const envs::traffic::RingRoadEnv*>(&env) != nullptr);
  return 1;
}

// the samples of every `every`-th environment step, each at its last SUMO step (the state the
// step's observation sees): steps 1, 1 + every, ... of the episode. On the ring this keeps what
// its own record_every_steps would, so its traces are as before.
envs::traffic::SpaceTimeRecorder EveryNthStep(
    const std::vector<envs::traffic::SpaceTimeSample>& all, int every, int sims_per_step) {
  envs::traffic::SpaceTimeRecorder kept;
  kept.Start(all.size() / static_cast<size_t>(every) + 1);
  const int64_t period = static_cast<int64_t>(every) * sims_per_step;
  int64_t sumo_step = -1;  // the index of a sample's SUMO step in the record
  for (size_t i = 0; i < all.size(); ++i) {
    if (i == 0 || all[i].time_s != all[i - 1].time_s) ++sumo_step;
    if (sumo_step % period == sims_per_step - 1) kept.Add(all[i]);
  }
  return kept;
}

// every vehicle's space-time samples under the policy, and under all-human driving, on the
// run's first evaluation episode (Ring Road, Highway)
void TraceTraffic(const config::RunConfig& config, const rl::TaskSpec& task,
                  const CheckpointedPolicy& loaded, const fs::path& out, int every,
                  nlohmann::json* summary) {
  Rng rng(config.run.seed, rl::kEvalStream);
  const uint64_t seed = rng.NextU64();
  for (const bool human : {false, true}) {
    envs::EnvOptions options = config.env;
    options.params["record_space_time"] = 1;
    // the trace thins the record itself (the highway has no record_every_steps)
    options.params.erase("record_every_steps");
    options.params["controlled_as_human"] = human ? 1 : 0;
    auto env = envs::MakeEnvironment(config.run.env, options);
    auto* traffic = dynamic_cast<envs::traffic::TrafficEnvironment*>(env.get());
    CHER_DEMAND(traffic != nullptr);
    if (const auto* highway = dynamic_cast<const envs::traffic::HighwayEnv*>(env.get())) {
      // the road the diagram's positions lie on, for the report's axes
      const envs::traffic::internal::HighwayLayout& road = highway->config().layout;
      (*summary)["road"] = {{"length_m", road.highway_length_m + road.slow_length_m},
                            {"slow_from_m", road.highway_length_m},
                            {"speed_limit_mps", road.highway_speed_mps},
                            {"slow_speed_mps", road.slow_speed_mps}};
    }
    const std::string name = human ? "final-space-time-human.csv" : "final-space-time.csv";
    rl::ActingPolicy policy(config.algo, task, config.exploration);
    policy.SetWeights(loaded.weights);
    rl::EvaluationRollout rollout(env.get(), &policy);
    const rl::RolloutEpisode episode = rollout.Run(seed, rng);
    CHER_THROW_UNLESS(!traffic->space_time().empty(), config.run.env,
                      " recorded no space-time samples");
    // written whole, then moved into place
    const fs::path partial = out / (name + ".partial");
    EveryNthStep(traffic->space_time(), every, SumoStepsPerStep(*env)).WriteCsv(partial.string());
    fs::rename(partial, out / name);
    std::printf("%s: return %.3f, %d steps%s\n", (out / name).c_str(), episode.ret, episode.length,
                human ? " (all human)" : "");
    nlohmann::json j = EpisodeJson(name, -1, seed, episode, *env);
    j["all_human"] = human;
    (*summary)["episodes"].push_back(j);
  }
}

}  // namespace

void WriteTraces(const TraceOptions& options) {
  CHER_THROW_UNLESS(options.space_time_every >= 1, "--space-time-every must be >= 1, got ",
                    options.space_time_every);
  const fs::path run_dir(options.run_dir);
  CHER_THROW_UNLESS(fs::is_directory(run_dir), options.run_dir,
                    " is not a run directory: a trace is written into its run");
  const RunPolicy run = LoadRunPolicy(options.run_dir, options.checkpoint);
  const config::RunConfig& config = run.config;
  const rl::TaskSpec task = config::TaskOf(config);
  const CheckpointedPolicy& loaded = run.policy;
  const fs::path out =
      options.out_dir.empty() ? run_dir / "trajectories" : fs::path(options.out_dir);
  fs::create_directories(out);
  nlohmann::json summary = {{"run_dir", fs::absolute(run_dir).lexically_normal().string()},
                            {"env", config.run.env},
                            {"algo", config.run.algo},
                            {"seed", config.run.seed},
                            {"checkpoint", loaded.path},
                            {"steps", loaded.steps},
                            {"episodes", nlohmann::json::array()}};
  if (config.run.env == "ring" || config.run.env == "highway") {
    TraceTraffic(config, task, loaded, out, options.space_time_every, &summary);
  } else {
    TraceMujoco(config, task, loaded, out, &summary);
  }
  WriteFileAtomically((out / "trace.json").string(), summary.dump(2) + "\n");
  std::printf("%s (policy of step %lld, %s)\n", (out / "trace.json").c_str(),
              static_cast<long long>(loaded.steps), loaded.path.c_str());
}

}  // namespace cher::actor
