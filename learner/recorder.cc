#include "learner/recorder.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/util/check.h"
#include "common/util/process.h"

namespace cher::learner {

const std::vector<std::string>& ProgressColumns() {
  static const std::vector<std::string> columns = {
      "steps", "episodes", "steps_per_s", "updates_worker", "updates_manager", "return_mean100",
      "eval_success", "lambda", "lambda_loss", "q_worker", "critic_loss_worker",
      "critic_loss_manager", "actor_loss_worker", "actor_loss_manager", "rss_mb", "wall_s",
      "weights_version", "replay_size", "updates_per_s", "eval_return",
      // the critics' own values, which the report
      // bounds by what the rewards allow
      "q_worker_critic", "q_manager",
      // the learner's sends the system refused (a full send queue, a firewall), over the segments
      "publish_refused",
      // the learner process's CPU seconds over the segments, every thread: what a run's updates
      // cost, whatever else shared the machine (wall_s counts that too)
      "learner_cpu_s"};
  return columns;
}

Recorder::Recorder(const std::string& run_dir, const envs::EnvSpec& task, int eval_episodes)
    : run_dir_(run_dir),
      task_(task),
      eval_episodes_(eval_episodes),
      progress_(run_dir + "/progress.csv", ProgressColumns()),
      episodes_(run_dir + "/episodes.csv", EpisodeColumns(task)),
      eval_(run_dir + "/eval.csv", EvalColumns(task)),
      earlier_transport_(CsvTable::Read(run_dir + "/transport.csv")),
      start_(Clock::now()),
      time_at_last_row_(start_),
      cpu_start_(ProcessCpuSeconds()) {
  for (double step : CsvTable::Read(run_dir + "/eval.csv").Numbers("steps")) {
    if (std::isfinite(step)) recorded_eval_steps_.insert(static_cast<int64_t>(step));
  }
}

int64_t Recorder::SupersedeAfter(int64_t steps) {
  int64_t moved = 0;
  moved += progress_.Supersede("steps", steps, run_dir_ + "/progress.superseded.csv");
  moved += episodes_.Supersede("steps", steps, run_dir_ + "/episodes.superseded.csv");
  moved += eval_.Supersede("steps", steps, run_dir_ + "/eval.superseded.csv");
  recorded_eval_steps_.erase(recorded_eval_steps_.upper_bound(steps), recorded_eval_steps_.end());
  // progress.csv's wall_s goes on from the segment continued (its time after the checkpoint is
  // not part of this run's history, as its rows are not)
  const CsvTable kept = CsvTable::Read(run_dir_ + "/progress.csv");
  const std::optional<double> wall = kept.Last("wall_s");
  wall_before_ = wall && std::isfinite(*wall) ? *wall : 0.0;
  const std::optional<double> cpu = kept.Last("learner_cpu_s");
  cpu_before_ = cpu && std::isfinite(*cpu) ? *cpu : 0.0;
  const std::optional<double> refused = kept.Last("publish_refused");
  refused_before_ = refused && std::isfinite(*refused) ? static_cast<int64_t>(*refused) : 0;
  return moved;
}

void Recorder::TrackEpisodes(const TransitionChunk& c, int64_t learner_steps) {
  const size_t num_info = c.info_names.size();
  int success_index = -1;
  for (size_t i = 0; i < num_info; ++i) {
    if (c.info_names[i] == "success") success_index = static_cast<int>(i);
  }
  EpisodeSum& open = open_episodes_[{c.actor_id, c.actor_incarnation}];
  for (int t = 0; t < c.num_steps; ++t) {
    open.ret += c.reward[t];
    ++open.length;
    if (!c.done[t] && !c.truncated[t]) continue;
    const float* info = c.info.data() + static_cast<size_t>(t) * num_info;
    std::vector<std::string> row = {
        Cell(int64_t{c.actor_id}),  Cell(c.actor_incarnation),
        Cell(learner_steps),        Cell(open.ret),
        Cell(int64_t{open.length}), success_index >= 0 ? Cell(double{info[success_index]}) : "0"};
    for (const auto& name : task_.info_names) {
      if (name == "success") continue;
      const auto it = std::find(c.info_names.begin(), c.info_names.end(), name);
      row.push_back(it == c.info_names.end() ? "" : Cell(double{info[it - c.info_names.begin()]}));
    }
    episodes_.Row(row);
    recent_returns_.push_back(open.ret);
    if (recent_returns_.size() > 100) recent_returns_.pop_front();
    ++episodes_count_;
    open = EpisodeSum{};
  }
}

std::optional<Evaluation> Recorder::AddEvalEpisode(const EpisodeSummary& episode) {
  const size_t targets = std::max<size_t>(1, task_.eval_targets.size());
  const int64_t block = static_cast<int64_t>(targets) * eval_episodes_;
  if (recorded_eval_steps_.contains(episode.learner_steps)) return std::nullopt;
  if (episode.episode_index < 0 || episode.episode_index >= block) return std::nullopt;
  EvalSum& e = evals_[episode.learner_steps];
  if (e.held.empty()) {
    e.held.assign(static_cast<size_t>(block), false);
    e.target_success.assign(targets, 0.0);
    e.target_episodes.assign(targets, 0);
    e.extras.assign(task_.eval_extras.size(), 0.0);
  }
  if (e.held[static_cast<size_t>(episode.episode_index)]) return std::nullopt;
  e.held[static_cast<size_t>(episode.episode_index)] = true;
  for (size_t k = 0; k < e.extras.size(); ++k) {
    const auto& names = episode.info_names;
    const auto at = std::find(names.begin(), names.end(), task_.eval_extras[k]);
    // an episode without the value counts as NaN: the mean then says it is missing
    e.extras[k] += at == names.end() ? std::numeric_limits<double>::quiet_NaN()
                                     : episode.info[static_cast<size_t>(at - names.begin())];
  }
  e.learner_steps = episode.learner_steps;
  e.weights_version = episode.weights_version;
  ++e.episodes;
  e.success += episode.success;
  e.ret += episode.episode_return;
  const size_t target = episode.target_index >= 0 ? static_cast<size_t>(episode.target_index) : 0;
  if (target < targets) {
    e.target_success[target] += episode.success;
    ++e.target_episodes[target];
  }
  if (e.episodes < block) return std::nullopt;

  Evaluation evaluation;
  evaluation.weights_version = e.weights_version;
  evaluation.learner_steps = e.learner_steps;
  evaluation.episodes = e.episodes;
  evaluation.success =
      task_.has_success ? e.success / e.episodes : std::numeric_limits<double>::quiet_NaN();
  evaluation.ret = e.ret / e.episodes;
  for (double sum : e.extras) evaluation.extras.push_back(sum / e.episodes);
  last_eval_success_ = evaluation.success;
  last_eval_return_ = evaluation.ret;
  WriteEvalRow(evaluation, e);
  recorded_eval_steps_.insert(evaluation.learner_steps);
  evals_.erase(evaluation.learner_steps);
  return evaluation;
}

void Recorder::WriteEvalRow(const Evaluation& evaluation, const EvalSum& sum) {
  std::vector<std::string> row = {Cell(evaluation.learner_steps), Cell(evaluation.weights_version),
                                  Cell(int64_t{evaluation.episodes})};
  if (task_.has_success) row.push_back(Cell(evaluation.success));
  row.push_back(Cell(evaluation.ret));
  for (size_t i = 0; task_.has_success && i < task_.eval_targets.size(); ++i) {
    row.push_back(
        Cell(sum.target_episodes[i] ? sum.target_success[i] / sum.target_episodes[i] : 0.0));
  }
  for (double mean : evaluation.extras) row.push_back(Cell(mean));
  eval_.Row(row);
  eval_.Flush();
}

void Recorder::StartClock(int64_t steps, int64_t updates_worker) {
  start_ = time_at_last_row_ = Clock::now();
  cpu_start_ = ProcessCpuSeconds();
  steps_at_last_row_ = steps;
  updates_at_last_row_ = updates_worker;
}

ProgressFigures Recorder::WriteProgress(const rl::LearnerMetrics& m, int64_t weights_version,
                                        int64_t replay_size, double q_manager,
                                        int64_t publish_refused) {
  const auto now = Clock::now();
  ProgressFigures figures;
  const double interval_s = std::chrono::duration<double>(now - time_at_last_row_).count();
  if (interval_s > 0) {
    figures.steps_per_s = (m.steps - steps_at_last_row_) / interval_s;
    figures.updates_per_s = (m.updates_worker - updates_at_last_row_) / interval_s;
  }
  time_at_last_row_ = now;
  steps_at_last_row_ = m.steps;
  updates_at_last_row_ = m.updates_worker;
  for (double r : recent_returns_) figures.return_mean100 += r;
  if (!recent_returns_.empty())
    figures.return_mean100 /= static_cast<double>(recent_returns_.size());
  figures.rss_mb = ResidentMb();
  const double wall_s = wall_before_ + std::chrono::duration<double>(now - start_).count();
  progress_.Row(
      {Cell(m.steps),
       Cell(episodes_count_),
       Cell(figures.steps_per_s),
       Cell(m.updates_worker),
       Cell(m.updates_manager),
       Cell(figures.return_mean100),
       Cell(task_.has_success ? last_eval_success_ : std::numeric_limits<double>::quiet_NaN()),
       Cell(m.lambda),
       Cell(m.lambda_loss),
       Cell(m.q_worker),
       Cell(m.critic_loss_worker),
       Cell(m.critic_loss_manager),
       Cell(m.actor_loss_worker),
       Cell(m.actor_loss_manager),
       Cell(figures.rss_mb),
       Cell(wall_s),
       Cell(weights_version),
       Cell(replay_size),
       Cell(figures.updates_per_s),
       Cell(last_eval_return_),
       Cell(m.q_worker_critic),
       Cell(q_manager),
       Cell(refused_before_ + publish_refused),
       Cell(cpu_before_ + ProcessCpuSeconds() - cpu_start_)});
  progress_.Flush();
  episodes_.Flush();
  return figures;
}

void Recorder::WriteTransport(int64_t learner_incarnation, const std::vector<std::string>& columns,
                              const std::vector<std::vector<std::string>>& rows) const {
  std::string text;
  // a cell of text (a host's name) quoted should it hold a comma
  auto add_line = [&text](std::vector<std::string> cells, const std::string& last) {
    cells.push_back(last);
    text += CsvLine(cells) + "\n";
  };
  add_line(columns, "learner_incarnation");
  // an earlier segment's rows under this header, matched by column name: a column its learner
  // did not write (learner_incarnation, host, last_heard_s, from before they were) is ""
  const std::optional<size_t> segment = earlier_transport_.Find("learner_incarnation");
  for (const auto& earlier : earlier_transport_.rows()) {
    std::vector<std::string> cells;
    for (const std::string& column : columns) {
      const std::optional<size_t> at = earlier_transport_.Find(column);
      cells.push_back(at ? earlier[*at] : "");
    }
    add_line(cells, segment ? earlier[*segment] : "");
  }
  for (const auto& row : rows) add_line(row, Cell(learner_incarnation));
  WriteFileAtomically(run_dir_ + "/transport.csv", text);
}

void Recorder::Flush() {
  progress_.Flush();
  episodes_.Flush();
  eval_.Flush();
}

void Recorder::SaveTotals(BinaryWriter& out) const {
  out.Write(episodes_count_);
  out.WriteVector(std::vector<double>(recent_returns_.begin(), recent_returns_.end()));
  out.Write(last_eval_success_);
  out.Write(last_eval_return_);
}

void Recorder::SaveOpenEpisodes(BinaryWriter& out) const {
  out.Write<int64_t>(static_cast<int64_t>(open_episodes_.size()));
  for (const auto& [key, sum] : open_episodes_) {
    out.Write(key.actor_id);
    out.Write(key.incarnation);
    out.Write(sum.ret);
    out.Write(sum.length);
  }
}

void Recorder::LoadTotals(BinaryReader& in) {
  episodes_count_ = in.Read<int64_t>();
  const auto returns = in.ReadVector<double>();
  recent_returns_.assign(returns.begin(), returns.end());
  last_eval_success_ = in.Read<double>();
  last_eval_return_ = in.Read<double>();
}

void Recorder::LoadOpenEpisodes(BinaryReader& in) {
  const auto open = in.Read<int64_t>();
  CHER_THROW_UNLESS(open >= 0 && open < 100000, "checkpoint holds ", open, " open episodes");
  open_episodes_.clear();
  for (int64_t i = 0; i < open; ++i) {
    ActorKey key;
    key.actor_id = in.Read<int32_t>();
    key.incarnation = in.Read<int64_t>();
    EpisodeSum sum;
    sum.ret = in.Read<double>();
    sum.length = in.Read<int32_t>();
    open_episodes_[key] = sum;
  }
}

}  // namespace cher::learner
