// cher-actor: one rollout actor (or the evaluation actor) of a run (see actor/actor_process.h).
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "actor/actor_process.h"
#include "actor/trace.h"
#include "common/config/run_config.h"
#include "common/util/process.h"

int main(int argc, char** argv) {
  CLI::App app{"cher-actor: steps a simulator with the newest weights, publishes transitions"};
  std::string config_path;
  int actor_id = 0;
  bool eval = false;
  cher::actor::TraceOptions trace;
  auto* config_opt = app.add_option("--config", config_path, "the run's resolved config.toml");
  app.add_option("--actor-id", actor_id, "training actor index, 0-based")->check(CLI::Range(0, 63));
  app.add_flag("--eval", eval, "be the evaluation actor (deterministic, pinned versions)");
  auto* trace_opt = app.add_option(
      "--trace", trace.run_dir,
      "write RUN_DIR/trajectories/: one deterministic evaluation episode of the checkpointed "
      "policy per target (path and goals; the ring's space-time samples beside all-human)");
  app.add_option("--trace-out", trace.out_dir, "with --trace: the folder instead of trajectories/")
      ->needs(trace_opt);
  app.add_option("--checkpoint", trace.checkpoint,
                 "with --trace: this checkpoint file instead of the newest good one")
      ->needs(trace_opt);
  app.add_option("--space-time-every", trace.space_time_every,
                 "with --trace on the ring: sample every N steps (default 5, 1 s)")
      ->needs(trace_opt);
  config_opt->excludes(trace_opt);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), 2);
  }
  if (trace_opt->count() > 0) {
    try {
      cher::actor::WriteTraces(trace);
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cher-actor --trace: %s\n", e.what());
      return 1;
    }
  }
  if (config_path.empty()) {
    std::fprintf(stderr, "cher-actor: --config (or --trace RUN_DIR) is required\n");
    return 2;
  }
  cher::DieWithParent();
  cher::OnStopSignal(&cher::actor::ActorProcess::RequestStop);
  cher::config::RunConfig config;
  try {
    config = cher::config::LoadRunConfig(config_path);
    cher::config::TaskOf(config);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-actor: %s\n", e.what());
    return 2;
  }
  try {
    cher::actor::ActorProcess actor(config, actor_id, eval);
    return actor.Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-actor: %s\n", e.what());
    return 1;
  }
}
