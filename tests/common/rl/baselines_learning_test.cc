// Learning on the analytic point task (common/rl/point_task.h) through the in-process driver
// (common/rl/inprocess_driver.cc) for the paper's hierarchical baselines HIRO and HAC
// (common/rl/hiro.cc, common/rl/hac.cc), seeded and bounded in steps.
#include <cstdio>

#include <gtest/gtest.h>

#include "common/rl/inprocess_driver.h"
#include "common/rl/point_task.h"

namespace cher::rl {
namespace {

// Trains `algo` and returns the best of the last three evaluations' success rates, printing the
// learning curve (steps vs success) for the record. The settings are learning_test.cc's.
double Train(Algo algo, int64_t steps) {
  RlConfig config;
  config.algo = algo;
  config.seed = 5;
  config.worker.hidden = {64, 64};
  config.manager.hidden = {64, 64};
  config.batch_size = 128;
  config.learning_starts = 1000;
  config.hac_threshold = 0.1;  // PointTask moves at most 0.1 per step
  PointTask train_env, eval_env;
  LearnerCore learner(config, TaskFromSpec(train_env.spec(), algo));
  DriverConfig driver_config;
  driver_config.total_steps = steps;
  driver_config.eval_every = steps / 10;
  driver_config.eval_episodes = 10;
  driver_config.exploration.random_steps = 1000;
  InProcessDriver driver(&train_env, &eval_env, &learner, driver_config);
  const DriverResult result = driver.Run([algo](const EvalPoint& p) {
    std::printf("curve %s steps=%lld success=%.2f return=%.2f\n", AlgoName(algo),
                static_cast<long long>(p.steps), p.success_rate, p.average_return);
  });
  std::printf("%s: %lld steps, %lld updates, %.1f s\n", AlgoName(algo),
              static_cast<long long>(result.steps), static_cast<long long>(result.updates),
              result.wall_s);
  double best_late = 0.0;
  for (size_t i = result.curve.size() - 3; i < result.curve.size(); ++i) {
    best_late = std::max(best_late, result.curve[i].success_rate);
  }
  return best_late;
}

TEST(BaselinesLearningTest, HiroLearns) { EXPECT_GE(Train(Algo::kHiro, 15000), 0.7); }

TEST(BaselinesLearningTest, HacLearns) { EXPECT_GE(Train(Algo::kHac, 15000), 0.7); }

}  // namespace
}  // namespace cher::rl
