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

#include "common/rl/learner_core.h"
#include "learner/recorder.h"

namespace cher::learner {

/// When to checkpoint, and how.
class Checkpointing {
 public:
  /// Checkpoints into `run_dir`/checkpoints every `every_steps` steps; `with_replay` keeps the
  /// replay in them. `log` receives one line per checkpoint written or refused.
  Checkpointing(const std::string& run_dir, int64_t every_steps, bool with_replay,
                std::function<void(const std::string&)> log);

  /// Whether a checkpoint is due at `steps`; when it is, the next one is moved past `steps`
  /// first, so a learner resumed from this checkpoint does not checkpoint again at once.
  bool DueAt(int64_t steps);

  /// Writes one. @throws cher::IoError when it cannot be written.
  void Write(const rl::LearnerCore& core, const Recorder& recorder);

  /// Restores `core` and `recorder` from the newest good checkpoint; one that fails its
  /// checksums is moved aside (`.damaged`) and logged. @throws cher::Error when none is good.
  void Restore(rl::LearnerCore* core, Recorder* recorder);

  int64_t next_at() const { return next_at_; }

 private:
  void RestoreProcessPart(std::istream& in, Recorder* recorder);

  std::string run_dir_;
  int64_t every_steps_;
  bool with_replay_;
  std::function<void(const std::string&)> log_;
  int64_t next_at_;
};

}  // namespace cher::learner
