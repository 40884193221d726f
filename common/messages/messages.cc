#include "common/messages/messages.h"

namespace cher {

void TransitionChunk::Resize(int32_t steps, int32_t num_info) {
  num_steps = steps;
  const auto n = static_cast<size_t>(steps);
  obs.assign(n * obs_dim, 0.0f);
  next_obs.assign(n * obs_dim, 0.0f);
  context.assign(n * context_dim, 0.0f);
  next_context.assign(n * context_dim, 0.0f);
  goal.assign(n * goal_dim, 0.0f);
  action.assign(n * action_dim, 0.0f);
  reward.assign(n, 0.0f);
  episode_step.assign(n, 0);
  episode_index.assign(n, 0);
  period_start.assign(n, 0);
  subgoal_tested.assign(n, 0);
  done.assign(n, 0);
  truncated.assign(n, 0);
  info_names.resize(static_cast<size_t>(num_info));
  info.assign(n * static_cast<size_t>(num_info), 0.0f);
  image.assign(n * static_cast<size_t>(image_bytes), 0);
  next_image.assign(n * static_cast<size_t>(image_bytes), 0);
}

}  // namespace cher
