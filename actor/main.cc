// cher-actor: one rollout actor (or the evaluation actor) of a run (see actor/actor_process.h).
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "actor/actor_process.h"
#include "actor/final_eval.h"
#include "actor/trace.h"
#include "actor/video.h"
#include "common/config/run_config.h"
#include "common/transport/lcm_transport.h"
#include "common/util/process.h"

namespace {

// A command that replays a trained policy: 0 when it wrote its files, 1 with its error.
template <typename F>
int RunReplay(const char* flag, F&& write) {
  try {
    write();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-actor %s: %s\n", flag, e.what());
    return cher::kExitFailure;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cher-actor: steps a simulator with the newest weights, publishes transitions"};
  std::string config_path;
  int actor_id = 0;
  bool eval = false;
  cher::actor::TraceOptions trace;
  cher::actor::VideoOptions video;
  std::string checkpoint;
  auto* config_opt = app.add_option("--config", config_path, "the run's resolved config.toml");
  app.add_option("--actor-id", actor_id, "training actor index, 0-based")->check(CLI::Range(0, 63));
  app.add_flag("--eval", eval, "be the evaluation actor (deterministic, pinned versions)");
  auto* trace_opt = app.add_option(
      "--trace", trace.run_dir,
      "write RUN_DIR/trajectories/: one deterministic evaluation episode of the checkpointed "
      "policy per target (path and goals; on the ring and the highway every vehicle's "
      "space-time samples, beside all-human driving on the same episode)");
  app.add_option("--trace-out", trace.out_dir, "with --trace: the folder instead of trajectories/")
      ->needs(trace_opt);
  auto* video_opt = app.add_option(
      "--video", video.run_dir,
      "render one deterministic evaluation episode of RUN_DIR's checkpointed policy (MuJoCo "
      "tasks; the manager's goal red, the target green) into --out");
  app.add_option("--out", video.out, "with --video: FILE.mp4, FILE.gif, or FILE.png (last frame)")
      ->needs(video_opt);
  app.add_option("--target", video.target,
                 "with --video: X,Y, one of the task's evaluation targets (default: its first)")
      ->needs(video_opt);
  app.add_option("--width", video.width, "with --video: pixels (default 480)")
      ->needs(video_opt)
      ->check(CLI::Range(16, 640));
  app.add_option("--height", video.height, "with --video: pixels (default 360)")
      ->needs(video_opt)
      ->check(CLI::Range(16, 480));
  app.add_option("--max-steps", video.max_steps, "with --video: show at most N steps (0: all)")
      ->needs(video_opt)
      ->check(CLI::NonNegativeNumber);
  cher::actor::FinalEvalOptions final_eval;
  auto* final_opt = app.add_option(
      "--final-eval", final_eval.policy,
      "play POLICY (a policy.ckpt, or a run directory keeping one) on its task's common episode "
      "set, deterministically, into --final-out");
  app.add_option("--episodes", final_eval.episodes, "with --final-eval: episodes per target")
      ->needs(final_opt)
      ->check(CLI::Range(1, 100000));
  app.add_option("--final-out", final_eval.out, "with --final-eval: the CSV to write")
      ->needs(final_opt);
  app.add_flag("--as-human", final_eval.as_human,
               "with --final-eval on a traffic task: the controlled vehicles drive as humans (the "
               "all-human reference on the same episodes)")
      ->needs(final_opt);
  final_opt->excludes(video_opt)->excludes(trace_opt);
  app.add_option("--checkpoint", checkpoint,
                 "with --trace or --video: this checkpoint file instead of the newest good one");
  video_opt->excludes(trace_opt);
  config_opt->excludes(video_opt);
  app.add_option("--space-time-every", trace.space_time_every,
                 "with --trace on the ring or the highway: sample every N steps (default 5: 1 s "
                 "on the ring, 6 s on the highway)")
      ->needs(trace_opt);
  config_opt->excludes(trace_opt);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), cher::kExitUsage);
  }
  if (!checkpoint.empty() && trace_opt->count() == 0 && video_opt->count() == 0) {
    std::fprintf(stderr, "cher-actor: --checkpoint needs --trace or --video\n");
    return cher::kExitUsage;
  }
  trace.checkpoint = video.checkpoint = checkpoint;
  if (final_opt->count() > 0) {
    if (!checkpoint.empty() || !config_path.empty()) {
      std::fprintf(stderr, "cher-actor: --final-eval takes the policy alone\n");
      return cher::kExitUsage;
    }
    return RunReplay("--final-eval", [&] { cher::actor::WriteFinalEval(final_eval); });
  }
  if (video_opt->count() > 0) return RunReplay("--video", [&] { cher::actor::WriteVideo(video); });
  if (trace_opt->count() > 0) return RunReplay("--trace", [&] { cher::actor::WriteTraces(trace); });
  if (config_path.empty()) {
    std::fprintf(stderr, "cher-actor: --config (or --trace / --video RUN_DIR) is required\n");
    return cher::kExitUsage;
  }
  cher::DieWithParent();
  cher::OnStopSignal(&cher::actor::ActorProcess::RequestStop);
  cher::config::RunConfig config;
  try {
    config = cher::config::LoadRunConfig(config_path);
    cher::config::TaskOf(config);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-actor: %s\n", e.what());
    return cher::kExitUsage;
  }
  try {
    cher::transport::LcmTransport transport(config.run.lcm_url);
    // refused for as long as it waits for a silent learner, it is as good as cut off
    transport.SetRefusalLimit(config.actor.learner_timeout_s);
    cher::actor::ActorProcess actor(config, actor_id, eval, &transport);
    return actor.Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-actor: %s\n", e.what());
    return cher::kExitFailure;
  }
}
