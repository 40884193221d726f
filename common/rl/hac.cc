#include "common/rl/hac.h"

#include <algorithm>
#include <cmath>

#include "common/util/check.h"

namespace cher::rl {

void AchievedGoal(const GoalSpace& goals, const float* start_obs, const float* end_obs,
                  float* goal) {
  for (int i = 0; i < goals.dim(); ++i) {
    const int j = goals.indices()[i];
    goal[i] = goals.mode() == envs::GoalMode::kRelative ? end_obs[j] - start_obs[j] : end_obs[j];
  }
}

bool GoalMissed(const GoalSpace& goals, const float* start_obs, const float* goal0,
                const float* end_obs, double threshold) {
  double sum = 0.0;
  for (int i = 0; i < goals.dim(); ++i) {
    const int j = goals.indices()[i];
    const double left = goals.mode() == envs::GoalMode::kRelative
                            ? start_obs[j] + goal0[i] - end_obs[j]
                            : goal0[i] - end_obs[j];
    sum += left * left;
  }
  return std::sqrt(sum) > threshold;
}

float HacPenalty(float period_reward, double gamma) {
  CHER_DEMAND(gamma >= 0.0 && gamma < 1.0);
  return static_cast<float>(std::min(static_cast<double>(period_reward), 0.0) / (1.0 - gamma));
}

int BuildHacManagerBatch(const ManagerBatch& in, const GoalSpace& goals, double gamma,
                         double threshold, ManagerBatch* out) {
  const int batch = static_cast<int>(in.goal.cols());
  int penalties = 0;
  for (int j = 0; j < batch; ++j) {
    if (in.tested[j] && GoalMissed(goals, in.state.col(j).data(), in.goal.col(j).data(),
                                   in.next_state.col(j).data(), threshold)) {
      ++penalties;
    }
  }
  const int total = batch + penalties;
  out->state.resize(in.state.rows(), total);
  out->next_state.resize(in.next_state.rows(), total);
  out->goal.resize(in.goal.rows(), total);
  out->reward.resize(1, total);
  out->not_done.resize(1, total);
  out->state.leftCols(batch) = in.state;
  out->next_state.leftCols(batch) = in.next_state;
  out->reward.leftCols(batch) = in.reward;
  out->not_done.leftCols(batch) = in.not_done;
  int extra = batch;
  for (int j = 0; j < batch; ++j) {
    const float* start = in.state.col(j).data();  // obs_0 first
    const float* end = in.next_state.col(j).data();
    AchievedGoal(goals, start, end, out->goal.col(j).data());
    if (in.tested[j] && GoalMissed(goals, start, in.goal.col(j).data(), end, threshold)) {
      out->state.col(extra) = in.state.col(j);
      out->next_state.col(extra) = in.next_state.col(j);
      out->goal.col(extra) = in.goal.col(j);
      out->reward(0, extra) = HacPenalty(in.reward(0, j), gamma);
      out->not_done(0, extra) = 0.f;
      ++extra;
    }
  }
  return penalties;
}

}  // namespace cher::rl
