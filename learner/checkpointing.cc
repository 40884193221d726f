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

namespace {

constexpr const char* kIdentitySection = "run-identity";
constexpr const char* kEvaluationsSection = "evaluations";

}  // namespace

std::string CheckpointIdentity::ToText() const {
  return "run_id " + run_id + "\nidentity_hash " + std::to_string(identity_hash) + "\nsteps " +
         std::to_string(steps) + "\n";
}

CheckpointIdentity CheckpointIdentity::FromText(std::string_view text, const std::string& what) {
  CheckpointIdentity id;
  std::istringstream in{std::string(text)};
  std::string key;
  bool run = false, hash = false, steps = false;
  while (in >> key) {
    if (key == "run_id") {
      run = static_cast<bool>(in >> id.run_id);
    } else if (key == "identity_hash") {
      hash = static_cast<bool>(in >> id.identity_hash);
    } else if (key == "steps") {
      steps = static_cast<bool>(in >> id.steps);
    } else {
      std::string ignored;
      in >> ignored;  // a later key: left for the version that knows it
    }
  }
  CHER_THROW_UNLESS(run && hash && steps, what, ": its section '", kIdentitySection,
                    "' lacks the run id, the identity hash or the steps");
  return id;
}

Checkpointing::Checkpointing(const std::string& run_dir, int64_t every_steps, bool with_replay,
                             CheckpointIdentity identity,
                             std::function<void(const std::string&)> log)
    : run_dir_(run_dir),
      every_steps_(every_steps),
      with_replay_(with_replay),
      identity_(std::move(identity)),
      log_(std::move(log)),
      next_at_(every_steps) {
  fs::create_directories(run_dir + "/checkpoints");
}

bool Checkpointing::DueAt(int64_t steps) {
  if (steps < next_at_) return false;
  while (next_at_ <= steps) next_at_ += every_steps_;
  return true;
}

void Checkpointing::Write(const rl::LearnerCore& core, const Recorder& recorder,
                          const EvalSchedule& schedule) {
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
  std::ostringstream evaluations;
  BinaryWriter schedule_writer(&evaluations);
  schedule.Save(schedule_writer);
  schedule_writer.Check();
  CheckpointIdentity identity = identity_;
  identity.steps = core.metrics().steps;
  const std::string identity_text = identity.ToText(), evaluations_bytes = evaluations.str();
  const std::string bytes = rl::EncodeCheckpoint(
      core_part.str(), process.str(),
      {{kIdentitySection, identity_text}, {kEvaluationsSection, evaluations_bytes}});
  WriteCheckpointKeepingPrevious(CheckpointPaths(run_dir_), bytes);
  log_("checkpoint at step " + std::to_string(core.metrics().steps) + " (" +
       Cell(static_cast<double>(bytes.size()) / (1 << 20)) + " MiB)");
}

void Checkpointing::Restore(rl::LearnerCore* core, Recorder* recorder, EvalSchedule* schedule) {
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
    CheckIdentity(*file, path);
    if (path != paths.latest) log_("resuming from the previous checkpoint, " + path);
    ViewStream in(file->core());
    core->Load(in);
    // a checkpoint written before sections holds the process part right after the core's
    ViewStream process_part(file->process());
    RestoreProcessPart(file->checked() ? process_part : in, recorder);
    if (const auto evaluations = file->section(kEvaluationsSection)) {
      ViewStream schedule_part(*evaluations);
      BinaryReader reader(&schedule_part);
      schedule->Load(reader);
    } else {
      schedule->StartAfter(core->metrics().steps);
      log_("the checkpoint predates evaluation schedules: evaluations go on from step " +
           std::to_string(schedule->next_step()) + ", none owed before it");
    }
    return;
  }
  CHER_THROW_UNLESS(false, "--resume: no usable checkpoint in ", run_dir_, "/checkpoints",
                    refusals.empty() ? " (none written)" : refusals);
}

void Checkpointing::CheckIdentity(const rl::CheckpointFile& file, const std::string& path) const {
  const auto section = file.section(kIdentitySection);
  if (!section) {
    log_(path + " predates run identities: taken as this run's");
    return;
  }
  const CheckpointIdentity theirs = CheckpointIdentity::FromText(*section, path);
  CHER_THROW_UNLESS(theirs.run_id == identity_.run_id, "--resume: ", path,
                    " is a checkpoint of run ", theirs.run_id, " (step ", theirs.steps,
                    "), not of this run, ", identity_.run_id,
                    "; a run resumes only from its own checkpoints");
  CHER_THROW_UNLESS(theirs.identity_hash == identity_.identity_hash, "--resume: ", path,
                    " was written under other settings (identity hash ", theirs.identity_hash,
                    ", this config's ", identity_.identity_hash,
                    "): the run's config.toml was changed after it started; a changed setting "
                    "is a new run");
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
