#pragma once
/// @file
/// The learner's checkpoints (DESIGN.md §5, docs/RELIABILITY.md): the learning core (with its
/// replay when asked), the recorder's totals and open episodes, and the step of the next
/// checkpoint, written as checkpoints/latest.ckpt keeping the one before as previous.ckpt; read
/// back from latest, or from previous when latest fails its checksums.

#include <cstdint>
#include <functional>
#include <istream>
#include <string>
#include <string_view>

#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "learner/eval_schedule.h"
#include "learner/recorder.h"

namespace cher::learner {

/// Which run a checkpoint belongs to (its section "run-identity"): a resume refuses a checkpoint
/// of another run, or of this run under settings that decide results differently.
struct CheckpointIdentity {
  std::string run_id;
  int64_t identity_hash = 0;  ///< config::IdentityHash of the run's config
  int64_t steps = 0;          ///< the learner's steps when it was written

  /// The section's text: one "key value" line each.
  std::string ToText() const;
  /// @throws cher::Error naming `what` for a malformed section.
  static CheckpointIdentity FromText(std::string_view text, const std::string& what);
};

/// When to checkpoint, and how.
class Checkpointing {
 public:
  /// Checkpoints into `run_dir`/checkpoints every `every_steps` steps, as checkpoints of the run
  /// `identity` names (its steps filled in at each write); `with_replay` keeps the replay in them.
  /// `log` receives one line per checkpoint written or refused.
  Checkpointing(const std::string& run_dir, int64_t every_steps, bool with_replay,
                CheckpointIdentity identity, std::function<void(const std::string&)> log);

  /// Whether a checkpoint is due at `steps`; when it is, the next one is moved past `steps`
  /// first, so a learner resumed from this checkpoint does not checkpoint again at once.
  bool DueAt(int64_t steps);

  /// Writes one. @throws cher::IoError when it cannot be written.
  void Write(const rl::LearnerCore& core, const Recorder& recorder, const EvalSchedule& schedule);

  /// Restores `core`, `recorder` and `schedule` from the newest good checkpoint; one that fails
  /// its checksums is moved aside (`.damaged`) and logged. A checkpoint written before schedules
  /// were saved restarts the schedule after its step, owing nothing.
  /// @throws cher::Error when none is good, and when the newest good one belongs to another run
  /// or to other settings (naming both; nothing is moved).
  void Restore(rl::LearnerCore* core, Recorder* recorder, EvalSchedule* schedule);

  int64_t next_at() const { return next_at_; }

 private:
  void RestoreProcessPart(std::istream& in, Recorder* recorder);
  void CheckIdentity(const rl::CheckpointFile& file, const std::string& path) const;

  std::string run_dir_;
  int64_t every_steps_;
  bool with_replay_;
  CheckpointIdentity identity_;
  std::function<void(const std::string&)> log_;
  int64_t next_at_;
};

}  // namespace cher::learner
