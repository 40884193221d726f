// cher-learner: the learner process of one run (see learner/learner_process.h).
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "common/config/run_config.h"
#include "common/util/check.h"
#include "common/util/process.h"
#include "learner/learner_process.h"

int main(int argc, char** argv) {
  CLI::App app{"cher-learner: ingests transitions over LCM, trains, broadcasts weights"};
  std::string config_path, run_dir;
  bool resume = false;
  app.add_option("--config", config_path, "the run's resolved config.toml")->required();
  app.add_option("--run-dir", run_dir, "the run directory to write")->required();
  app.add_flag("--resume", resume, "continue from RUN_DIR/checkpoints/latest.ckpt");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), 2);
  }
  cher::DieWithParent();
  cher::OnStopSignal(&cher::learner::LearnerProcess::RequestStop);
  cher::config::RunConfig config;
  try {
    config = cher::config::LoadRunConfig(config_path);
    cher::config::TaskOf(config);  // the config must be resolved
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-learner: %s\n", e.what());
    return 2;
  }
  try {
    cher::learner::LearnerProcess learner(config, run_dir, resume);
    return learner.Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-learner: %s\n", e.what());
    return 1;
  }
}
