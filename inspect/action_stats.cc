#include "inspect/action_stats.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/config/run_config.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/event_log.h"
#include "common/transport/wire_types.h"
#include "common/util/check.h"
#include "inspect/log_summary.h"

namespace cher::inspect {
namespace {

namespace t = transport;

// Running sums of one dimension.
struct Sums {
  double n = 0, sum = 0, sum2 = 0, low = 0, high = 0;
  void Add(double x, double lo, double hi) {
    n += 1;
    sum += x;
    sum2 += x * x;
    const double margin = 0.01 * (hi - lo);
    low += x <= lo + margin ? 1 : 0;
    high += x >= hi - margin ? 1 : 0;
  }
};

struct WindowSums {
  int64_t first_chunk = 0, chunks = 0, steps = 0;
  double reward = 0;
  std::vector<Sums> actions, goals;
};

DimensionStats Finish(const std::string& name, double lo, double hi, const Sums& s) {
  DimensionStats d;
  d.name = name;
  d.low = lo;
  d.high = hi;
  if (s.n == 0) return d;
  d.mean = s.sum / s.n;
  d.sd = std::sqrt(std::max(0.0, s.sum2 / s.n - d.mean * d.mean));
  d.at_low = s.low / s.n;
  d.at_high = s.high / s.n;
  return d;
}

void Accumulate(const TransitionChunk& c, const envs::EnvSpec& task, WindowSums* w) {
  w->actions.resize(static_cast<size_t>(c.action_dim));
  w->goals.resize(static_cast<size_t>(c.goal_dim));  // none for a flat agent
  ++w->chunks;
  w->steps += c.num_steps;
  for (int32_t s = 0; s < c.num_steps; ++s) {
    w->reward += c.reward[s];
    for (int32_t i = 0; i < c.action_dim; ++i) {
      w->actions[i].Add(c.action[static_cast<size_t>(s) * c.action_dim + i], task.action_low[i],
                        task.action_high[i]);
    }
    for (int32_t i = 0; i < c.goal_dim; ++i) {
      w->goals[i].Add(c.goal[static_cast<size_t>(s) * c.goal_dim + i], task.goal_low[i],
                      task.goal_high[i]);
    }
  }
}

WindowStats FinishWindow(const WindowSums& w, const envs::EnvSpec& task) {
  WindowStats out;
  out.first_chunk = w.first_chunk;
  out.chunks = w.chunks;
  out.steps = w.steps;
  out.reward_mean = w.steps ? w.reward / static_cast<double>(w.steps) : 0.0;
  for (size_t i = 0; i < w.actions.size(); ++i) {
    out.actions.push_back(Finish("action[" + std::to_string(i) + "]", task.action_low[i],
                                 task.action_high[i], w.actions[i]));
  }
  for (size_t i = 0; i < w.goals.size(); ++i) {
    out.goals.push_back(
        Finish("goal[" + std::to_string(i) + "]", task.goal_low[i], task.goal_high[i], w.goals[i]));
  }
  return out;
}

// The run's resolved config from the journal's first event.
config::RunConfig JournalConfig(transport::LogReader& reader, const std::string& journal) {
  auto first = reader.Next();
  CHER_THROW_UNLESS(first.has_value(), journal, " holds no events",
                    reader.damage() ? " (" + reader.damage()->reason + ")" : "");
  const auto parts = transport::SplitChannel(first->channel);
  CHER_THROW_UNLESS(parts && parts->second == "CONFIG", journal, ": the first event is on ",
                    first->channel, ", expected CHER/<run>/CONFIG (is this a learner's journal?)");
  auto message = t::Decode<ConfigMessage>(first->data, t::Expectations{});
  CHER_THROW_UNLESS(message.ok(), journal,
                    ": the CONFIG event does not decode: ", message.error().message);
  return config::ParseRunConfig(message.value().config_toml, journal + " CONFIG");
}

}  // namespace

ActionStats SummarizeActions(const std::string& journal, int64_t window) {
  CHER_THROW_UNLESS(window >= 1, "the window must hold at least one chunk, got ", window);
  ActionStats stats;
  int64_t total = 0;
  config::RunConfig config;
  {
    transport::LogReader reader(journal);
    config = JournalConfig(reader, journal);
    const std::string channel = t::ChannelName(config.run.run_id, t::Stream::kTransitions);
    while (auto event = reader.Next()) total += event->channel == channel;
    stats.damage = reader.damage();
  }
  CHER_THROW_UNLESS(total > 0, journal, " holds no chunk of run ", config.run.run_id);
  stats.run_id = config.run.run_id;
  stats.chunks = total;
  const envs::EnvSpec& task = config.task;
  const rl::TaskSpec task_spec = config::TaskOf(config);
  const rl::TaskShape& shape = task_spec.shape;
  t::Expectations expect;
  expect.run_id = config.run.run_id;
  expect.dims = t::ExpectedDims{shape.obs_dim, shape.context_dim, shape.goal_dim, shape.action_dim,
                                static_cast<int32_t>(task_spec.image.size())};
  WindowSums first, last;
  last.first_chunk = std::max<int64_t>(0, total - window);
  transport::LogReader reader(journal);
  JournalConfig(reader, journal);
  const std::string channel = t::ChannelName(config.run.run_id, t::Stream::kTransitions);
  int64_t index = 0;
  // the chunks counted above (a live journal grows meanwhile), or to the damage they stopped at
  while (index < total) {
    auto event = reader.Next();
    if (!event) break;
    if (event->channel != channel) continue;
    auto chunk = t::Decode<TransitionChunk>(event->data, expect);
    CHER_THROW_UNLESS(chunk.ok(), journal, ": chunk at byte ", event->offset,
                      " does not decode: ", chunk.error().message);
    if (index < window) Accumulate(chunk.value(), task, &first);
    if (index >= last.first_chunk) Accumulate(chunk.value(), task, &last);
    ++index;
  }
  if (index < total) {
    // the file changed between the two reads
    stats.chunks = index;
    stats.damage = reader.damage();
  }
  stats.first = FinishWindow(first, task);
  stats.last = FinishWindow(last, task);
  return stats;
}

std::string FormatActionStats(const ActionStats& stats) {
  std::ostringstream out;
  if (stats.damage) out << DescribeLogStop(*stats.damage, "the summary") << "\n";
  out << stats.run_id << ": " << stats.chunks << " chunks";
  if (stats.damage) out << " before byte " << stats.damage->offset;
  out << "\n";
  char line[256];
  for (const WindowStats* w : {&stats.first, &stats.last}) {
    out << (w == &stats.first ? "first " : "last ") << w->chunks << " chunks (from chunk "
        << w->first_chunk << ", " << w->steps << " steps), reward per step " << w->reward_mean
        << "\n";
    out << "  dimension        bounds               mean        sd   at low  at high\n";
    for (const auto* dims : {&w->actions, &w->goals}) {
      for (const DimensionStats& d : *dims) {
        std::snprintf(line, sizeof line, "  %-12s [%8.3g, %8.3g] %10.4f %9.4f %7.1f%% %7.1f%%\n",
                      d.name.c_str(), d.low, d.high, d.mean, d.sd, 100 * d.at_low, 100 * d.at_high);
        out << line;
      }
    }
  }
  return out.str();
}

}  // namespace cher::inspect
