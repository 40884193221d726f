#include "learner/eval_schedule.h"

#include <utility>

#include "common/util/check.h"

namespace cher::learner {

EvalSchedule::EvalSchedule(rl::EvalGrid grid) : grid_(grid), next_step_(grid.NextAfter(0)) {}

int64_t EvalSchedule::Take(WeightsVersion weights) {
  const int64_t step = next_step_;
  weights.learner_steps = step;
  pending_[step] = std::move(weights);
  if (step >= grid_.total_steps) {
    final_taken_ = true;
  } else {
    next_step_ = grid_.NextAfter(step);
  }
  return step;
}

const WeightsVersion* EvalSchedule::Oldest() const {
  return pending_.empty() ? nullptr : &pending_.begin()->second;
}

void EvalSchedule::DropRecorded(const std::set<int64_t>& recorded) {
  for (int64_t step : recorded) pending_.erase(step);
}

void EvalSchedule::StartAfter(int64_t steps) {
  pending_.clear();
  final_taken_ = steps >= grid_.total_steps;
  next_step_ = final_taken_ ? grid_.total_steps : grid_.NextAfter(steps);
}

void EvalSchedule::Save(BinaryWriter& out) const {
  out.WriteTag("eval-schedule");
  out.Write(grid_.every_steps);
  out.Write(grid_.total_steps);
  out.Write(next_step_);
  out.Write<int8_t>(final_taken_);
  out.Write<int64_t>(static_cast<int64_t>(pending_.size()));
  for (const auto& [step, w] : pending_) {
    out.Write(step);
    out.Write(w.learner_incarnation);
    out.Write(w.version);
    out.Write(w.config_hash);
    out.Write<int64_t>(static_cast<int64_t>(w.net_names.size()));
    for (size_t i = 0; i < w.net_names.size(); ++i) {
      out.WriteString(w.net_names[i]);
      out.WriteVector(w.net_params[i]);
    }
  }
  out.WriteTag("end");
}

void EvalSchedule::Load(BinaryReader& in) {
  in.ExpectTag("eval-schedule");
  const auto every = in.Read<int64_t>();
  const auto total = in.Read<int64_t>();
  CHER_THROW_UNLESS(every == grid_.every_steps && total == grid_.total_steps,
                    "the checkpoint's evaluation grid (every ", every, " steps of ", total,
                    ") is not this run's (every ", grid_.every_steps, " of ", grid_.total_steps,
                    ")");
  next_step_ = in.Read<int64_t>();
  final_taken_ = in.Read<int8_t>() != 0;
  const auto count = in.Read<int64_t>();
  CHER_THROW_UNLESS(count >= 0 && count <= total / every + 1, "the checkpoint owes ", count,
                    " evaluations on a grid of ", total / every + 1);
  pending_.clear();
  for (int64_t i = 0; i < count; ++i) {
    const auto step = in.Read<int64_t>();
    CHER_THROW_UNLESS(grid_.Contains(step), "the checkpoint owes an evaluation at step ", step,
                      ", which is not on the grid");
    WeightsVersion& w = pending_[step];
    w.learner_steps = step;
    w.learner_incarnation = in.Read<int64_t>();
    w.version = in.Read<int64_t>();
    w.config_hash = in.Read<int64_t>();
    const auto nets = in.Read<int64_t>();
    CHER_THROW_UNLESS(nets >= 0 && nets <= 8, "a pending evaluation with ", nets, " networks");
    for (int64_t k = 0; k < nets; ++k) {
      w.net_names.push_back(in.ReadString());
      w.net_params.push_back(in.ReadVector<float>());
    }
  }
  in.ExpectTag("end");
}

}  // namespace cher::learner
