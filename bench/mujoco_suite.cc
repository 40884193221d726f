// The MuJoCo half of the "envs" benchmark suite: each MuJoCo environment's step rate beside the
// bare frame_skip × mj_step rate of the same model doing the same physics (DESIGN.md §4, §7). The
// cher-bench binary links cher::envs and cher::envs_mujoco for it. Then the cost of a rendered
// frame per step, and of Visual Ant Maze's images.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "bench/bench_row.h"
#include "bench/suites.h"
#include "bench/timing.h"
#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/mujoco/renderer.h"
#include "common/envs/mujoco/step_replay.h"
#include "common/envs/registry.h"
#include "common/util/rng.h"

namespace cher::bench {
namespace {

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

// Environment steps/s with uniform random actions, a frame rendered after each step or not.
double StepsPerSecond(envs::MujocoEnvironment& env, envs::OffscreenRenderer* renderer,
                      const BenchOptions& options) {
  const envs::EnvSpec& spec = env.spec();
  envs::Observation obs = envs::Observation::For(spec);
  Rng rng(3);
  env.Reset(1, &obs);
  std::vector<double> action(spec.action_low.size());
  uint64_t checksum = 0;
  const double s = MedianSecondsPerCall(options, [&] {
    for (size_t i = 0; i < action.size(); ++i) {
      action[i] = rng.Uniform(spec.action_low[i], spec.action_high[i]);
    }
    const envs::StepOutcome out = env.Step(action, &obs);
    if (out.done || out.truncated) env.Reset(rng.NextU64(), &obs);
    if (renderer != nullptr) checksum += renderer->Render({})[0];
  });
  if (checksum == 1) std::fprintf(stderr, " ");  // keeps the frames from being optimised away
  return 1.0 / s;
}

// The manager's images: env_step_visual-ant-maze_vs_ant-maze, ours = Visual Ant Maze's steps/s
// (a 32 x 32 top-down image drawn after each), reference = Ant Maze's (the same physics, no image):
// the share of the actor's step rate left with images; and env_render_topdown_32x32, the time of
// one such image alone (OSMesa on this machine's CPU), no reference.
std::vector<BenchRow> RunImageRows(const BenchOptions& options) {
  std::vector<BenchRow> rows;
  const auto visual = envs::MakeEnvironment("visual-ant-maze");
  const auto state = envs::MakeEnvironment("ant-maze");
  BenchRow step;
  step.name = "env_step_visual-ant-maze_vs_ant-maze";
  step.ours = StepsPerSecond(dynamic_cast<envs::MujocoEnvironment&>(*visual), nullptr, options);
  step.reference = StepsPerSecond(dynamic_cast<envs::MujocoEnvironment&>(*state), nullptr, options);
  step.unit = Unit::kPerS;
  std::fprintf(stderr, "envs: visual-ant-maze %.0f steps/s with its image, ant-maze %.0f\n",
               step.ours, *step.reference);
  rows.push_back(step);

  // the task's own model: its walls, its renderer settings (no multisampling)
  auto& ant = dynamic_cast<envs::MujocoEnvironment&>(*visual);
  envs::Observation obs = envs::Observation::For(ant.spec());
  ant.Reset(1, &obs);
  envs::OffscreenRenderer renderer(&ant, 32, 32);
  const std::vector<envs::SceneMarker> no_markers;
  envs::FreeCamera camera;  // Visual Ant Maze's: 15 above the ant, looking down
  camera.lookat = {ant.qpos()[0], ant.qpos()[1], 0.0};
  uint64_t checksum = 0;
  const double s = MedianSecondsPerCall(
      options, [&] { checksum += renderer.RenderFreeCamera(camera, no_markers)[0]; });
  if (checksum == 1) std::fprintf(stderr, " ");  // keeps the frames from being optimised away
  BenchRow render;
  render.name = "env_render_topdown_32x32";
  render.ours = 1e6 * s;
  render.unit = Unit::kUs;
  std::fprintf(stderr, "envs: a 32 x 32 top-down frame takes %.0f us\n", render.ours);
  rows.push_back(render);
  return rows;
}

// env_step_rendered_<name>_480x360: ours = environment steps/s with a 480 × 360 frame rendered
// by MuJoCo on OSMesa after every step (what `cher-inspect video` does), reference = the same
// steps without frames; the ratio is the share of the step rate left with images.
std::vector<BenchRow> RunRenderRows(const BenchOptions& options) {
  std::vector<BenchRow> rows;
  for (const char* name : {"point-maze", "ant-maze"}) {
    const auto env = envs::MakeEnvironment(name);
    auto& mujoco_env = dynamic_cast<envs::MujocoEnvironment&>(*env);
    envs::OffscreenRenderer renderer(&mujoco_env, 480, 360);
    BenchRow row;
    row.name = std::string("env_step_rendered_") + name + "_480x360";
    row.reference = StepsPerSecond(mujoco_env, nullptr, options);
    row.ours = StepsPerSecond(mujoco_env, &renderer, options);
    row.unit = Unit::kPerS;
    std::fprintf(stderr, "envs: %s %.0f steps/s with a frame each, %.0f without\n", name, row.ours,
                 *row.reference);
    rows.push_back(row);
  }
  for (const BenchRow& row : RunImageRows(options)) rows.push_back(row);
  return rows;
}

}  // namespace

/// The MuJoCo rows of the "envs" suite: env_step_<name>_vs_raw, ours = environment steps/s,
/// reference = the raw frame_skip × mj_step rate of the same model in environment steps/s (median
/// of interleaved repetitions of one recorded stretch of experience, replayed through each).
std::vector<BenchRow> RunMujocoSuite(const BenchOptions& options) {
  std::vector<BenchRow> rows;
  const int repetitions = std::max(options.repetitions, 1);
  const double seconds = options.min_time_s / repetitions;
  for (const char* name :
       {"point-maze", "ant-maze", "ant-four-rooms", "ant-gather", "visual-ant-maze"}) {
    const auto env = envs::MakeEnvironment(name);
    auto& mujoco_env = dynamic_cast<envs::MujocoEnvironment&>(*env);
    // size one replay from a short calibration so that it takes about `seconds`
    envs::StepReplay probe(mujoco_env, 200, 1);
    const double probe_s = std::max(probe.Time().env_s, 1e-6);
    const auto steps = static_cast<int64_t>(std::max(200.0, 200.0 * seconds / probe_s));
    envs::StepReplay replay(mujoco_env, steps, 7);
    std::vector<double> ours, reference;
    for (int rep = 0; rep < repetitions; ++rep) {
      const envs::ReplayTimes times = replay.Time();
      ours.push_back(static_cast<double>(steps) / times.env_s);
      reference.push_back(static_cast<double>(steps) / times.raw_s);
    }
    BenchRow row;
    row.name = std::string("env_step_") + name + "_vs_raw";
    row.ours = Median(ours);
    row.reference = Median(reference);
    row.unit = Unit::kPerS;
    std::fprintf(stderr, "envs: %s %.0f env steps/s, raw %.0f (%lld steps per repetition%s)\n",
                 name, row.ours, *row.reference, static_cast<long long>(steps),
                 replay.last_replays_matched() ? "" : ", TRAJECTORIES DIFFER");
    rows.push_back(row);
  }
  for (const BenchRow& row : RunRenderRows(options)) rows.push_back(row);
  return rows;
}

}  // namespace cher::bench
