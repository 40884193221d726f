#pragma once
/// @file
/// A learner checkpoint on disk (DESIGN.md §5): a checked file (util/checked_file.h) whose
/// section "learner-core" is LearnerCore::Save's bytes and "learner-process" the learner
/// process's own counters (absent in --replay's checkpoints). A checkpoint written before
/// sections (the core's bytes, then the process's, unchecked) is still read.

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/util/checked_file.h"

namespace cher::rl {

/// The checkpoints a run keeps (RUN_DIR/checkpoints/): the newest and the one before it, so a
/// damaged newest one has a fallback. A write goes to a temporary file first; then latest
/// becomes previous and the new file latest.
struct CheckpointPaths {
  explicit CheckpointPaths(const std::string& run_dir)
      : latest(run_dir + "/checkpoints/latest.ckpt"),
        previous(run_dir + "/checkpoints/previous.ckpt") {}
  std::string latest, previous;
};

/// A checkpoint file read whole, its checksums verified.
class CheckpointFile {
 public:
  /// @throws cher::Error naming `path` when it cannot be read, fails a checksum, or is not a
  /// cher checkpoint at all.
  static CheckpointFile Read(const std::string& path);

  /// The bytes LearnerCore::Load reads (for an unchecked checkpoint: the whole file, of which
  /// Load reads its part and the process part follows).
  std::string_view core() const;
  /// The learner process's section ("" when there is none).
  std::string_view process() const;
  /// Whether the file had checksums (false: written before sections, nothing verified).
  bool checked() const { return checked_; }
  /// Any other section by name (the run's identity, its owed evaluations), when the file has it.
  std::optional<std::string_view> section(const std::string& name) const;

 private:
  std::string bytes_;
  size_t core_at_ = 0, core_size_ = 0, process_at_ = 0, process_size_ = 0;
  std::map<std::string, std::pair<size_t, size_t>, std::less<>> others_;  // name: (at, size)
  bool checked_ = false;
};

/// The first of `paths` that exists and passes its checksums, as (path, file); nullopt when
/// none does, with each one refused and why appended to `refusals` (one "\n  path: why" each).
std::optional<std::pair<std::string, CheckpointFile>> FirstGoodCheckpoint(
    const std::vector<std::string>& paths, std::string* refusals);

/// A checkpoint file's bytes for the core and process sections and any `others`.
std::string EncodeCheckpoint(std::string_view core, std::string_view process,
                             const std::vector<FileSection>& others = {});

}  // namespace cher::rl
