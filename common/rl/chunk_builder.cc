#include "common/rl/chunk_builder.h"

#include <algorithm>

#include "common/util/check.h"

namespace cher::rl {

int ChunkStepsWithinBudget(const TransitionChunk& h, int num_info, int chunk_steps) {
  CHER_THROW_UNLESS(chunk_steps >= 1, "chunk_steps must be at least 1, got ", chunk_steps);
  // per step: the float arrays, reward and info, the int and flag arrays, the two frames
  const int64_t floats = 2 * int64_t{h.obs_dim} + 2 * int64_t{h.context_dim} + h.goal_dim +
                         h.action_dim + 1 + num_info;
  const int64_t per_step = 4 * floats + 4 + 8 + 4 * 1 + 2 * int64_t{h.image_bytes};
  // the fixed part: header fields, names and info names, generously
  const int64_t fixed = 1024 + int64_t{num_info} * 64;
  const int64_t fit = std::max<int64_t>(1, (kChunkByteBudget - fixed) / per_step);
  return static_cast<int>(std::min<int64_t>(chunk_steps, fit));
}

ChunkBuilder::ChunkBuilder(const TransitionChunk& header, std::vector<std::string> info_names,
                           int chunk_steps)
    : chunk_(header),
      chunk_steps_(
          ChunkStepsWithinBudget(header, static_cast<int>(info_names.size()), chunk_steps)) {
  // size once for a full chunk, then shrink: growing back within capacity never reallocates
  const auto num_info = static_cast<int32_t>(info_names.size());
  chunk_.Resize(chunk_steps, num_info);
  chunk_.Resize(0, num_info);
  chunk_.info_names = std::move(info_names);
}

bool ChunkBuilder::Add(const StepRecord& step) {
  TransitionChunk& c = chunk_;
  const int t = c.num_steps;
  if (t == 0) {
    c.seq = next_seq_;
    c.learner_incarnation = learner_incarnation_;
    c.weights_version = weights_version_;
    c.actor_steps = actor_steps_;
  }
  auto put = [t](const float* src, int dim, std::vector<float>* dst) {
    dst->resize(static_cast<size_t>(t + 1) * dim);
    if (dim > 0) std::copy_n(src, dim, dst->data() + static_cast<int64_t>(t) * dim);
  };
  const size_t n = static_cast<size_t>(t) + 1;
  for (auto* v : {&c.reward}) v->resize(n);
  c.episode_step.resize(n);
  c.episode_index.resize(n);
  for (auto* v : {&c.period_start, &c.subgoal_tested, &c.done, &c.truncated}) v->resize(n);
  c.info.resize(n * c.info_names.size());
  put(step.obs, c.obs_dim, &c.obs);
  put(step.next_obs, c.obs_dim, &c.next_obs);
  put(step.context, c.context_dim, &c.context);
  put(step.next_context, c.context_dim, &c.next_context);
  put(step.goal, c.goal_dim, &c.goal);
  put(step.action, c.action_dim, &c.action);
  if (c.image_bytes > 0) {
    auto put_frame = [&c, t](const uint8_t* src, std::vector<uint8_t>* dst) {
      CHER_DEMAND(src != nullptr);
      dst->resize(static_cast<size_t>(t + 1) * c.image_bytes);
      std::copy_n(src, c.image_bytes, dst->data() + static_cast<int64_t>(t) * c.image_bytes);
    };
    put_frame(step.image, &c.image);
    put_frame(step.next_image, &c.next_image);
  }
  c.reward[t] = step.reward;
  c.episode_step[t] = step.episode_step;
  c.episode_index[t] = step.episode_index;
  c.period_start[t] = step.period_start;
  c.subgoal_tested[t] = step.subgoal_tested;
  c.done[t] = step.done;
  c.truncated[t] = step.truncated;
  const size_t num_info = c.info_names.size();
  for (size_t i = 0; i < num_info; ++i) {
    c.info[t * num_info + i] = static_cast<float>(step.info[i]);
  }
  ++c.num_steps;
  ++actor_steps_;
  return c.num_steps == chunk_steps_;
}

void ChunkBuilder::Clear() {
  if (chunk_.num_steps == 0) return;
  ++next_seq_;
  chunk_.Resize(0, static_cast<int32_t>(chunk_.info_names.size()));
}

}  // namespace cher::rl
