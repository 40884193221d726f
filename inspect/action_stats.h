#pragma once
/// @file
/// What a run's policies did, read from its journal: the distribution of the worker's actions and
/// the manager's goals over the first and the last chunks the learner ingested — mean, standard
/// deviation and the share at each bound. A policy that saturates (tanh outputs pinned at a bound,
/// only the exploration noise left) shows as a small spread and a large share at one bound.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/transport/event_log.h"

namespace cher::inspect {

/// One action or goal dimension over a window of chunks.
struct DimensionStats {
  std::string name;              ///< "action[0]", "goal[3]"
  double low = 0.0, high = 0.0;  ///< its bounds (the run's [task])
  double mean = 0.0, sd = 0.0;
  double at_low = 0.0, at_high = 0.0;  ///< shares within 1 % of the range of each bound
};

/// A window of consecutive ingested chunks.
struct WindowStats {
  int64_t first_chunk = 0;  ///< index among the journal's chunks (0-based)
  int64_t chunks = 0;
  int64_t steps = 0;
  double reward_mean = 0.0;  ///< environment reward per step
  std::vector<DimensionStats> actions;
  std::vector<DimensionStats> goals;
};

/// The first and the last `window` chunks of a journal (fewer when it holds fewer).
struct ActionStats {
  std::string run_id;
  int64_t chunks = 0;
  WindowStats first, last;
  /// Where the journal could not be read further (its seals checked): the chunks counted, and
  /// the last window, end there. A torn tail (a write cut short: its learner still writes, or
  /// was killed) is how a live journal ends; anything else is damage inside it.
  std::optional<transport::LogDamage> damage;
};

/// Reads `journal` (a learner's journal.lcm: its first event is the run's CONFIG) twice, counting
/// then summarising, up to its end or the first damage (ActionStats::damage). @throws cher::Error
/// when the file is not a journal, holds no chunk, or a chunk does not decode (naming its byte
/// offset).
ActionStats SummarizeActions(const std::string& journal, int64_t window);

/// A plain-text table of both windows; where the journal stopped early, a first line says at
/// which byte and why, and that the last window ends there.
std::string FormatActionStats(const ActionStats& stats);

}  // namespace cher::inspect
