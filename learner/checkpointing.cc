#include "learner/checkpointing.h"

#include <filesystem>
#include <optional>
#include <sstream>
#include <utility>

#include "common/rl/checkpoint_file.h"
#include "common/util/binary_io.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"
#include "learner/run_files.h"

namespace cher::learner {

namespace fs = std::filesystem;

Checkpointing::Checkpointing(const std::string& run_dir, int64_t every_steps, bool with_replay,
                             std::function<void(const std::string&)> log)
    : run_dir_(run_dir),
      every_steps_(every_steps),
      with_replay_(with_replay),
      log_(std::move(log)),
      next_at_(every_steps) {
  fs::create_directories(run_dir + "/checkpoints");
}

bool Checkpointing::DueAt(int64_t steps) {
  if (steps < next_at_) return false;
  while (next_at_ <= steps) next_at_ += every_steps_;
  return true;
}

void Checkpointing::Write(const rl::LearnerCore& core, const Recorder& recorder) {
  std::ostringstream core_part;
  core.Save(core_part, with_replay_);
  // the process part's layout is that of checkpoints written before these were parts: the
  // recorder's totals, the next checkpoint's step, the recorder's open episodes
  std::ostringstream process;
  BinaryWriter writer(&process);
  writer.WriteTag("learner-process");
  recorder.SaveTotals(writer);
  writer.Write(next_at_);
  recorder.SaveOpenEpisodes(writer);
  writer.WriteTag("end");
  writer.Check();
  const std::string bytes = rl::EncodeCheckpoint(core_part.str(), process.str());
  WriteCheckpointKeepingPrevious(CheckpointPaths(run_dir_), bytes);
  log_("checkpoint at step " + std::to_string(core.metrics().steps) + " (" +
       Cell(static_cast<double>(bytes.size()) / (1 << 20)) + " MiB)");
}

void Checkpointing::Restore(rl::LearnerCore* core, Recorder* recorder) {
  const CheckpointPaths paths(run_dir_);
  std::string refusals;
  for (const std::string& path : {paths.latest, paths.previous}) {
    if (!fs::exists(path)) continue;
    std::optional<rl::CheckpointFile> file;
    try {
      file = rl::CheckpointFile::Read(path);
    } catch (const Error& e) {
      // kept for a look, out of the way of the next checkpoint's rotation
      const std::string aside = path + ".damaged";
      std::error_code ignored;
      fs::rename(path, aside, ignored);
      log_(std::string("checkpoint refused: ") + e.what() + "; moved to " + aside);
      refusals += std::string("\n  ") + e.what();
      continue;
    }
    if (path != paths.latest) log_("resuming from the previous checkpoint, " + path);
    ViewStream in(file->core());
    core->Load(in);
    // a checkpoint written before sections holds the process part right after the core's
    ViewStream process_part(file->process());
    RestoreProcessPart(file->checked() ? process_part : in, recorder);
    return;
  }
  CHER_THROW_UNLESS(false, "--resume: no usable checkpoint in ", run_dir_, "/checkpoints",
                    refusals.empty() ? " (none written)" : refusals);
}

void Checkpointing::RestoreProcessPart(std::istream& in, Recorder* recorder) {
  BinaryReader reader(&in);
  reader.ExpectTag("learner-process");
  recorder->LoadTotals(reader);
  next_at_ = reader.Read<int64_t>();
  recorder->LoadOpenEpisodes(reader);
  reader.ExpectTag("end");
}

}  // namespace cher::learner
