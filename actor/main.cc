// cher-actor: one rollout actor (or the evaluation actor) of a run (see actor/actor_process.h).
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "actor/actor_process.h"
#include "common/config/run_config.h"
#include "common/util/process.h"

int main(int argc, char** argv) {
  CLI::App app{"cher-actor: steps a simulator with the newest weights, publishes transitions"};
  std::string config_path;
  int actor_id = 0;
  bool eval = false;
  app.add_option("--config", config_path, "the run's resolved config.toml")->required();
  app.add_option("--actor-id", actor_id, "training actor index, 0-based")->check(CLI::Range(0, 63));
  app.add_flag("--eval", eval, "be the evaluation actor (deterministic, pinned versions)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), 2);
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
