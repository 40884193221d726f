#include "common/rl/replay.h"

#include <algorithm>
#include <cmath>

#include "common/util/check.h"

namespace cher::rl {
namespace {

bool AllFinite(const std::vector<float>& values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

// Copies `n` floats of row `row` from `src` to `dst` column `col`.
void CopyColumn(const std::vector<float>& src, int64_t row, int n, nn::Matrix* dst, int col,
                int dst_row = 0) {
  if (n == 0) return;
  std::copy_n(src.data() + row * n, n, dst->col(col).data() + dst_row);
}

}  // namespace

HierarchicalReplay::HierarchicalReplay(const TaskShape& shape, const GoalSpace& goals,
                                       int meta_period, int64_t capacity_transitions,
                                       double reward_scale, WorkerSampling worker_sampling,
                                       int image_bytes)
    : shape_(shape),
      goals_(goals),
      k_(meta_period),
      reward_scale_(reward_scale),
      worker_cuts_at_termination_(shape.goal_dim == 0 ||
                                  !worker_sampling.bootstraps_at_termination),
      worker_samples_period_end_(shape.goal_dim == 0 || worker_sampling.samples_period_end),
      image_bytes_(image_bytes),
      capacity_periods_(capacity_transitions / meta_period) {
  CHER_THROW_UNLESS(capacity_periods_ >= 1, "replay capacity ", capacity_transitions,
                    " holds no period of ", meta_period, " steps");
  CHER_THROW_UNLESS(goals.dim() == shape.goal_dim, "goal space has ", goals.dim(),
                    " dimensions, task shape says ", shape.goal_dim);
  const int64_t rows = capacity_periods_ * k_;
  length_.assign(capacity_periods_, 0);
  obs_.assign(rows * shape.obs_dim, 0.f);
  next_obs_.assign(rows * shape.obs_dim, 0.f);
  context_.assign(rows * shape.context_dim, 0.f);
  next_context_.assign(rows * shape.context_dim, 0.f);
  goal_.assign(rows * shape.goal_dim, 0.f);
  action_.assign(rows * shape.action_dim, 0.f);
  reward_.assign(rows, 0.f);
  worker_reward_.assign(rows, 0.f);
  done_.assign(rows, 0);
  truncated_.assign(rows, 0);
  tested_.assign(rows, 0);
  CHER_THROW_UNLESS(image_bytes >= 0, "image_bytes is ", image_bytes, ", expected >= 0");
  first_image_.assign(static_cast<size_t>(capacity_periods_) * image_bytes, 0);
  end_image_.assign(first_image_.size(), 0);
}

bool HierarchicalReplay::Validate(const TransitionChunk& c, IngestStatus* status) const {
  const auto n = static_cast<size_t>(c.num_steps);
  const bool dims_ok =
      c.num_steps > 0 && c.obs_dim == shape_.obs_dim && c.context_dim == shape_.context_dim &&
      c.goal_dim == shape_.goal_dim && c.action_dim == shape_.action_dim &&
      c.obs.size() == n * c.obs_dim && c.next_obs.size() == n * c.obs_dim &&
      c.context.size() == n * c.context_dim && c.next_context.size() == n * c.context_dim &&
      c.goal.size() == n * c.goal_dim && c.action.size() == n * c.action_dim &&
      c.reward.size() == n && c.period_start.size() == n && c.done.size() == n &&
      c.truncated.size() == n && c.subgoal_tested.size() == n && c.image_bytes == image_bytes_ &&
      c.image.size() == n * c.image_bytes && c.next_image.size() == n * c.image_bytes;
  if (!dims_ok) {
    *status = IngestStatus::kRejectedDimensions;
    return false;
  }
  if (!AllFinite(c.obs) || !AllFinite(c.next_obs) || !AllFinite(c.context) ||
      !AllFinite(c.next_context) || !AllFinite(c.goal) || !AllFinite(c.action) ||
      !AllFinite(c.reward)) {
    *status = IngestStatus::kRejectedNonFinite;
    return false;
  }
  return true;
}

IngestStatus HierarchicalReplay::Ingest(const TransitionChunk& chunk) {
  IngestStatus status = IngestStatus::kAccepted;
  if (!Validate(chunk, &status)) {
    if (status == IngestStatus::kRejectedDimensions) ++counters_.rejected_dimensions;
    if (status == IngestStatus::kRejectedNonFinite) ++counters_.rejected_non_finite;
    return status;
  }
  // stream bookkeeping: a new incarnation or a seq gap cuts the open period
  auto [it, is_new] = open_.try_emplace(chunk.actor_id);
  OpenPeriod& open = it->second;
  if (is_new || open.incarnation != chunk.actor_incarnation) {
    if (!is_new) ++counters_.restarts;
    ResetOpen(&open);
    open.incarnation = chunk.actor_incarnation;
    open.next_seq = chunk.seq;
  }
  if (chunk.seq < open.next_seq) {
    ++counters_.duplicate_or_late;
    return IngestStatus::kDuplicateOrLate;
  }
  if (chunk.seq > open.next_seq) {
    counters_.lost_chunks += chunk.seq - open.next_seq;
    ResetOpen(&open);
  }
  open.next_seq = chunk.seq + 1;
  ++counters_.chunks;

  for (int t = 0; t < chunk.num_steps; ++t) {
    if (chunk.period_start[t]) {
      // a period that ended short without an episode end is still a valid period
      if (open.length > 0) Commit(&open);
      open.started = true;
    }
    if (!open.started) {
      ++counters_.steps_dropped;  // the stream began mid-period: its start is unknown
      continue;
    }
    AppendStep(chunk, t, &open);
    ++counters_.steps;
    if (chunk.done[t] || chunk.truncated[t] || open.length == k_) {
      Commit(&open);
      // after an episode end the next step is a reset, which the actor marks as a period start
      if (chunk.done[t] || chunk.truncated[t]) open.started = false;
    }
  }
  return IngestStatus::kAccepted;
}

void HierarchicalReplay::ResetOpen(OpenPeriod* open) {
  counters_.steps_dropped += open->length;
  open->length = 0;
  open->started = false;
  for (auto* v : {&open->obs, &open->next_obs, &open->context, &open->next_context, &open->goal,
                  &open->action, &open->reward}) {
    v->clear();
  }
  open->done.clear();
  open->truncated.clear();
  open->tested.clear();
  open->first_image.clear();
  open->last_next_image.clear();
}

void HierarchicalReplay::AppendStep(const TransitionChunk& c, int t, OpenPeriod* open) {
  auto append = [t](const std::vector<float>& src, int dim, std::vector<float>* dst) {
    dst->insert(dst->end(), src.begin() + static_cast<int64_t>(t) * dim,
                src.begin() + static_cast<int64_t>(t + 1) * dim);
  };
  append(c.obs, c.obs_dim, &open->obs);
  append(c.next_obs, c.obs_dim, &open->next_obs);
  append(c.context, c.context_dim, &open->context);
  append(c.next_context, c.context_dim, &open->next_context);
  append(c.goal, c.goal_dim, &open->goal);
  append(c.action, c.action_dim, &open->action);
  open->reward.push_back(c.reward[t]);
  open->done.push_back(c.done[t]);
  open->truncated.push_back(c.truncated[t]);
  open->tested.push_back(c.subgoal_tested[t]);
  if (image_bytes_ > 0) {
    const auto frame = static_cast<int64_t>(t) * image_bytes_;
    if (open->length == 0) {
      open->first_image.assign(c.image.begin() + frame, c.image.begin() + frame + image_bytes_);
    }
    open->last_next_image.assign(c.next_image.begin() + frame,
                                 c.next_image.begin() + frame + image_bytes_);
  }
  ++open->length;
}

void HierarchicalReplay::Commit(OpenPeriod* open) {
  const int64_t p = head_;
  const int old_length = length_[p];
  const TaskShape& s = shape_;
  for (int i = 0; i < open->length; ++i) {
    const int64_t row = StepIndex(p, i);
    auto put = [&](const std::vector<float>& src, int dim, std::vector<float>* dst) {
      std::copy_n(src.data() + static_cast<int64_t>(i) * dim, dim, dst->data() + row * dim);
    };
    put(open->obs, s.obs_dim, &obs_);
    put(open->next_obs, s.obs_dim, &next_obs_);
    put(open->context, s.context_dim, &context_);
    put(open->next_context, s.context_dim, &next_context_);
    put(open->goal, s.goal_dim, &goal_);
    put(open->action, s.action_dim, &action_);
    reward_[row] = open->reward[i];
    done_[row] = open->done[i];
    truncated_[row] = open->truncated[i];
    tested_[row] = open->tested[i];
    worker_reward_[row] =
        s.goal_dim > 0
            ? goals_.IntrinsicReward(obs_.data() + row * s.obs_dim, goal_.data() + row * s.goal_dim,
                                     next_obs_.data() + row * s.obs_dim)
            : static_cast<float>(reward_scale_ * open->reward[i]);
  }
  if (image_bytes_ > 0) {
    std::copy_n(open->first_image.data(), image_bytes_, first_image_.data() + p * image_bytes_);
    std::copy_n(open->last_next_image.data(), image_bytes_, end_image_.data() + p * image_bytes_);
  }
  length_[p] = open->length;
  size_transitions_ += open->length - old_length;
  size_periods_ = std::min(size_periods_ + 1, capacity_periods_);
  head_ = (head_ + 1) % capacity_periods_;
  ++counters_.periods;
  // keep the stream open for the next period, without the committed steps
  const int64_t incarnation = open->incarnation;
  const int64_t next_seq = open->next_seq;
  const bool started = open->started;
  open->length = 0;  // committed, so ResetOpen counts nothing as dropped
  ResetOpen(open);
  open->incarnation = incarnation;
  open->next_seq = next_seq;
  open->started = started;
}

int HierarchicalReplay::WorkerSteps(int64_t period) const {
  const int length = length_[period];
  return worker_samples_period_end_ || length == 1 ? length : length - 1;
}

void HierarchicalReplay::PickWorkerStep(Rng& rng, int64_t* period, int* step) const {
  // rejection sampling makes the pairs uniform over the steps drawn from
  const int most = worker_samples_period_end_ || k_ == 1 ? k_ : k_ - 1;
  do {
    *period = static_cast<int64_t>(rng.Below(static_cast<uint64_t>(size_periods_)));
    *step = static_cast<int>(rng.Below(static_cast<uint64_t>(most)));
  } while (*step >= WorkerSteps(*period));
}

void HierarchicalReplay::SizeWorkerBatch(int state_dim, int batch_size, WorkerBatch* b) const {
  b->state.resize(state_dim, batch_size);
  b->next_state.resize(state_dim, batch_size);
  b->action.resize(shape_.action_dim, batch_size);
  b->reward.resize(1, batch_size);
  b->not_done.resize(1, batch_size);
}

void HierarchicalReplay::SampleWorker(int batch_size, Rng& rng, WorkerBatch* b) const {
  CHER_DEMAND(size_transitions_ > 0);
  const TaskShape& s = shape_;
  SizeWorkerBatch(s.obs_dim + (s.goal_dim > 0 ? s.goal_dim : s.context_dim), batch_size, b);
  for (int col = 0; col < batch_size; ++col) {
    int64_t p;
    int i;
    PickWorkerStep(rng, &p, &i);
    const int64_t row = StepIndex(p, i);
    CopyColumn(obs_, row, s.obs_dim, &b->state, col);
    CopyColumn(next_obs_, row, s.obs_dim, &b->next_state, col);
    if (s.goal_dim > 0) {
      CopyColumn(goal_, row, s.goal_dim, &b->state, col, s.obs_dim);
      goals_.Transition(obs_.data() + row * s.obs_dim, goal_.data() + row * s.goal_dim,
                        next_obs_.data() + row * s.obs_dim,
                        b->next_state.col(col).data() + s.obs_dim);
    } else {
      CopyColumn(context_, row, s.context_dim, &b->state, col, s.obs_dim);
      CopyColumn(next_context_, row, s.context_dim, &b->next_state, col, s.obs_dim);
    }
    CopyColumn(action_, row, s.action_dim, &b->action, col);
    b->reward(0, col) = worker_reward_[row];
    b->not_done(0, col) = done_[row] && worker_cuts_at_termination_ ? 0.f : 1.f;
  }
}

void HierarchicalReplay::SampleWorkerHindsight(int batch_size, double fraction, Rng& rng,
                                               WorkerBatch* b) const {
  CHER_DEMAND(size_transitions_ > 0 && shape_.goal_dim > 0);
  const TaskShape& s = shape_;
  SizeWorkerBatch(s.obs_dim + s.goal_dim, batch_size, b);
  for (int col = 0; col < batch_size; ++col) {
    int64_t p;
    int i;
    PickWorkerStep(rng, &p, &i);
    const int64_t row = StepIndex(p, i);
    const float* obs = obs_.data() + row * s.obs_dim;
    const float* next = next_obs_.data() + row * s.obs_dim;
    float* goal = b->state.col(col).data() + s.obs_dim;
    CopyColumn(obs_, row, s.obs_dim, &b->state, col);
    CopyColumn(next_obs_, row, s.obs_dim, &b->next_state, col);
    const bool hindsight = rng.Uniform() < fraction;
    if (hindsight) {
      // the goal the period actually achieved, as step i would have carried it by h
      const float* end = next_obs_.data() + StepIndex(p, length_[p] - 1) * s.obs_dim;
      for (int g = 0; g < s.goal_dim; ++g) {
        const int j = goals_.indices()[g];
        goal[g] = goals_.mode() == envs::GoalMode::kRelative ? end[j] - obs[j] : end[j];
      }
      b->reward(0, col) = goals_.IntrinsicReward(obs, goal, next);
    } else {
      CopyColumn(goal_, row, s.goal_dim, &b->state, col, s.obs_dim);
      b->reward(0, col) = worker_reward_[row];
    }
    goals_.Transition(obs, goal, next, b->next_state.col(col).data() + s.obs_dim);
    CopyColumn(action_, row, s.action_dim, &b->action, col);
    b->not_done(0, col) = done_[row] && worker_cuts_at_termination_ ? 0.f : 1.f;
  }
}

void HierarchicalReplay::SampleManager(int batch_size, Rng& rng, ManagerBatch* b,
                                       bool whole_periods) const {
  CHER_DEMAND(size_periods_ > 0);
  const TaskShape& s = shape_;
  const int state_dim = s.obs_dim + s.context_dim;
  b->state.resize(state_dim, batch_size);
  b->next_state.resize(state_dim, batch_size);
  b->goal.resize(s.goal_dim, batch_size);
  b->reward.resize(1, batch_size);
  b->not_done.resize(1, batch_size);
  b->start_obs.resize(s.obs_dim, batch_size);
  b->worker_obs.resize(s.obs_dim, batch_size);
  b->worker_next_obs.resize(s.obs_dim, batch_size);
  b->worker_action.resize(s.action_dim, batch_size);
  b->tested.resize(batch_size);
  b->image.resize(image_bytes_, batch_size);
  b->next_image.resize(image_bytes_, batch_size);
  if (whole_periods) {
    b->period_obs.resize(static_cast<int64_t>(s.obs_dim) * k_, batch_size);
    b->period_action.resize(static_cast<int64_t>(s.action_dim) * k_, batch_size);
    b->period_length.resize(batch_size);
  }
  for (int col = 0; col < batch_size; ++col) {
    const auto p = static_cast<int64_t>(rng.Below(static_cast<uint64_t>(size_periods_)));
    const int length = length_[p];
    const int64_t first = StepIndex(p, 0);
    const int64_t last = StepIndex(p, length - 1);
    CopyColumn(obs_, first, s.obs_dim, &b->state, col);
    CopyColumn(context_, first, s.context_dim, &b->state, col, s.obs_dim);
    CopyColumn(next_obs_, last, s.obs_dim, &b->next_state, col);
    CopyColumn(next_context_, last, s.context_dim, &b->next_state, col, s.obs_dim);
    CopyColumn(goal_, first, s.goal_dim, &b->goal, col);
    double sum = 0.0;
    for (int i = 0; i < length; ++i) sum += reward_[first + i];
    b->reward(0, col) = static_cast<float>(reward_scale_ * sum);
    b->not_done(0, col) = done_[last] ? 0.f : 1.f;
    const int i = static_cast<int>(rng.Below(static_cast<uint64_t>(WorkerSteps(p))));
    CopyColumn(obs_, first, s.obs_dim, &b->start_obs, col);
    CopyColumn(obs_, first + i, s.obs_dim, &b->worker_obs, col);
    CopyColumn(next_obs_, first + i, s.obs_dim, &b->worker_next_obs, col);
    CopyColumn(action_, first + i, s.action_dim, &b->worker_action, col);
    b->tested[col] = tested_[first];
    if (image_bytes_ > 0) {
      const uint8_t* start = first_image_.data() + p * image_bytes_;
      const uint8_t* end = end_image_.data() + p * image_bytes_;
      float* image = b->image.col(col).data();
      float* next_image = b->next_image.col(col).data();
      for (int j = 0; j < image_bytes_; ++j) {
        image[j] = static_cast<float>(start[j]) * (1.0f / 255.0f);
        next_image[j] = static_cast<float>(end[j]) * (1.0f / 255.0f);
      }
    }
    if (whole_periods) {
      // period rows are contiguous in storage, so the whole period is one copy per field
      b->period_length[col] = length;
      std::copy_n(obs_.data() + first * s.obs_dim, static_cast<int64_t>(length) * s.obs_dim,
                  b->period_obs.col(col).data());
      std::copy_n(action_.data() + first * s.action_dim,
                  static_cast<int64_t>(length) * s.action_dim, b->period_action.col(col).data());
    }
  }
}

void HierarchicalReplay::Save(BinaryWriter& out) const {
  out.WriteTag("replay-v2");
  out.Write(shape_);
  out.Write<int32_t>(k_);
  out.Write(capacity_periods_);
  out.Write(head_);
  out.Write(size_periods_);
  out.Write(size_transitions_);
  out.Write(counters_);
  out.WriteVector(length_);
  for (const auto* v : {&obs_, &next_obs_, &context_, &next_context_, &goal_, &action_, &reward_,
                        &worker_reward_}) {
    out.WriteVector(*v);
  }
  out.WriteVector(done_);
  out.WriteVector(truncated_);
  out.WriteVector(tested_);
  // frames only where the task has them, so the checkpoints of every other task are unchanged
  if (image_bytes_ > 0) {
    out.WriteVector(first_image_);
    out.WriteVector(end_image_);
  }
  out.Write<int64_t>(static_cast<int64_t>(open_.size()));
  for (const auto& [actor, open] : open_) {
    out.Write(actor);
    out.Write(open.incarnation);
    out.Write(open.next_seq);
    out.Write<int8_t>(open.started);
    out.Write<int32_t>(open.length);
    for (const auto* v : {&open.obs, &open.next_obs, &open.context, &open.next_context, &open.goal,
                          &open.action, &open.reward}) {
      out.WriteVector(*v);
    }
    out.WriteVector(open.done);
    out.WriteVector(open.truncated);
    out.WriteVector(open.tested);
    if (image_bytes_ > 0) {
      out.WriteVector(open.first_image);
      out.WriteVector(open.last_next_image);
    }
  }
}

void HierarchicalReplay::Load(BinaryReader& in) {
  in.ExpectTag("replay-v2");
  const auto shape = in.Read<TaskShape>();
  const auto k = in.Read<int32_t>();
  const auto capacity = in.Read<int64_t>();
  CHER_THROW_UNLESS(shape.obs_dim == shape_.obs_dim && shape.context_dim == shape_.context_dim &&
                        shape.goal_dim == shape_.goal_dim && shape.action_dim == shape_.action_dim,
                    "checkpoint replay has dimensions obs ", shape.obs_dim, " context ",
                    shape.context_dim, " goal ", shape.goal_dim, " action ", shape.action_dim,
                    "; this learner has obs ", shape_.obs_dim, " context ", shape_.context_dim,
                    " goal ", shape_.goal_dim, " action ", shape_.action_dim);
  CHER_THROW_UNLESS(k == k_ && capacity == capacity_periods_, "checkpoint replay holds ", capacity,
                    " periods of ", k, "; this learner ", capacity_periods_, " of ", k_);
  head_ = in.Read<int64_t>();
  size_periods_ = in.Read<int64_t>();
  size_transitions_ = in.Read<int64_t>();
  counters_ = in.Read<IngestCounters>();
  in.ReadArrayInto(length_.data(), static_cast<int64_t>(length_.size()));
  for (auto* v : {&obs_, &next_obs_, &context_, &next_context_, &goal_, &action_, &reward_,
                  &worker_reward_}) {
    in.ReadArrayInto(v->data(), static_cast<int64_t>(v->size()));
  }
  in.ReadArrayInto(done_.data(), static_cast<int64_t>(done_.size()));
  in.ReadArrayInto(truncated_.data(), static_cast<int64_t>(truncated_.size()));
  in.ReadArrayInto(tested_.data(), static_cast<int64_t>(tested_.size()));
  if (image_bytes_ > 0) {
    in.ReadArrayInto(first_image_.data(), static_cast<int64_t>(first_image_.size()));
    in.ReadArrayInto(end_image_.data(), static_cast<int64_t>(end_image_.size()));
  }
  open_.clear();
  const auto streams = in.Read<int64_t>();
  CHER_THROW_UNLESS(streams >= 0 && streams < (1 << 20), "checkpoint has ", streams, " streams");
  for (int64_t n = 0; n < streams; ++n) {
    const auto actor = in.Read<int32_t>();
    OpenPeriod& open = open_[actor];
    open.incarnation = in.Read<int64_t>();
    open.next_seq = in.Read<int64_t>();
    open.started = in.Read<int8_t>() != 0;
    open.length = in.Read<int32_t>();
    for (auto* v : {&open.obs, &open.next_obs, &open.context, &open.next_context, &open.goal,
                    &open.action, &open.reward}) {
      *v = in.ReadVector<float>();
    }
    open.done = in.ReadVector<int8_t>();
    open.truncated = in.ReadVector<int8_t>();
    open.tested = in.ReadVector<int8_t>();
    if (image_bytes_ > 0) {
      open.first_image = in.ReadVector<uint8_t>();
      open.last_next_image = in.ReadVector<uint8_t>();
    }
  }
}

}  // namespace cher::rl
