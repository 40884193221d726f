#include "coordinator/train.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include "common/config/learner_memory.h"
#include "common/nn/precision.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/policy_file.h"
#include "common/util/check.h"
#include "common/util/csv.h"
#include "common/util/dir_lock.h"
#include "common/util/process.h"
#include "common/util/supervisor.h"
#include "coordinator/display.h"
#include "coordinator/report.h"
#include "coordinator/run_children.h"
#include "coordinator/run_files.h"
#include "coordinator/run_seal.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

uint64_t RandomBits() {
  std::random_device device;
  return (static_cast<uint64_t>(device()) << 32) ^ device();
}

// a line for the run's own coordinator log and the user's terminal
class EventLog {
 public:
  EventLog(std::ostream& err, bool terminal) : err_(err), terminal_(terminal) {}
  void Open(const fs::path& path) { file_.open(path, std::ios::app); }
  void Line(const std::string& text) {
    ClearProgress();
    err_ << "cher: " << text << "\n";
    err_.flush();
    if (file_.is_open()) file_ << Stamp() << " " << text << "\n" << std::flush;
  }
  void Progress(const std::string& text) {
    if (terminal_) {
      err_ << "\r\033[K" << text << std::flush;
      progress_shown_ = true;
    } else {
      err_ << "cher: " << text << "\n" << std::flush;
    }
  }
  void ClearProgress() {
    if (progress_shown_) err_ << "\r\033[K";
    progress_shown_ = false;
  }

 private:
  static std::string Stamp() {
    const std::time_t now = std::time(nullptr);
    char buffer[32];
    std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    return buffer;
  }

  std::ostream& err_;
  bool terminal_;
  bool progress_shown_ = false;
  std::ofstream file_;
};

bool HasCheckpoint(const fs::path& run_dir) {
  // previous.ckpt alone: a learner killed while rotating its checkpoints
  const rl::CheckpointPaths paths(run_dir.string());
  return fs::exists(paths.latest) || fs::exists(paths.previous);
}

// the last line a cher program wrote about its failure ("cher-learner: ..."), so the terminal
// says why and not only where to look
std::optional<std::string> LastErrorLine(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line;
  std::optional<std::string> last;
  while (std::getline(in, line)) {
    if (line.rfind("cher-", 0) == 0 && line.find(": ") != std::string::npos) {
      last = line.substr(line.find(": ") + 2);
    }
  }
  return last;
}

}  // namespace

std::string FinishedLearnersStopReason(const std::string& learner_log) {
  // (a final evaluation the budget's end went without, Finish says from eval.csv)
  static const std::string kFinishing = "finishing: ", kBudget = "step budget reached";
  std::ifstream in(learner_log);
  std::string line, why;
  while (std::getline(in, line)) {
    const size_t at = line.find(kFinishing);
    if (at != std::string::npos) why = line.substr(at + kFinishing.size());
  }
  if (why.empty() || why.rfind(kBudget, 0) == 0) return "steps reached";
  return why;
}

bool StopRequested() { return ScopedStopSignals::requested(); }

std::string ExecutableDirectory() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

namespace {

// The run's two programs, beside this executable unless the options say where.
struct Programs {
  std::string learner, actor;
  // the first that cannot be executed, checked once the config is known good and before
  // anything is made
  std::optional<std::string> Missing() const {
    for (const std::string& program : {learner, actor}) {
      if (::access(program.c_str(), X_OK) != 0) return program;
    }
    return std::nullopt;
  }
};

Programs FindPrograms(const TrainOptions& options) {
  return {ProgramPath(options.bin_dir, "cher-learner"), ProgramPath(options.bin_dir, "cher-actor")};
}

// What phase 1 settles: the run's config and its directory, held by this process.
struct RunSetup {
  config::RunConfig config;
  fs::path run_dir;
  bool resuming = false;
  bool config_changed = false;            // a resumed run's config.toml needs rewriting
  bool sealed = false;                    // the run directory holds its identity.json
  std::optional<DirectoryLock> run_lock;  // one writer per run directory, held until we return
};

std::string LockRole(const TrainOptions& options) {
  return options.resume_dir.empty() ? "cher-coordinator train" : "cher-coordinator train --resume";
}

std::optional<TrainResult> MissingProgram(const Programs& programs, EventLog& log) {
  const auto missing = programs.Missing();
  if (!missing) return std::nullopt;
  log.Line("error: cannot execute '" + *missing +
           "': build the cher-learner and cher-actor targets");
  return TrainResult{};
}

// Phase 1, resuming: the run directory's own config. @returns a result when the run ends here
// (it is already finished, or a program is missing). @throws on a bad directory or config.
std::optional<TrainResult> SetUpResume(const TrainOptions& options, const Programs& programs,
                                       RunSetup* setup, std::ostream& out, EventLog& log) {
  CHER_THROW_UNLESS(options.transfer_worker.empty(),
                    "--transfer-worker starts a run; a resumed run keeps its own");
  setup->run_dir = options.resume_dir;
  const fs::path& run_dir = setup->run_dir;
  CHER_THROW_UNLESS(IsRunDir(run_dir.string()), "--resume '", run_dir.string(),
                    "' is not a run directory (no config.toml)");
  setup->run_lock = DirectoryLock::Acquire((run_dir / "run.lock").string(), LockRole(options));
  config::RunConfig& config = setup->config;
  config = config::LoadRunConfig((run_dir / "config.toml").string());
  // a config.toml from before learner.threads existed resolves it now, and records it
  if (config.learner.threads == 0) {
    config.learner.threads = config::AutoLearnerThreads(options.concurrent_runs);
    setup->config_changed = true;
  }
  config::CheckLearnerThreads(config);
  // a run resumed on a smaller machine than the one it started on
  config::CheckLearnerMemory(config, config::MachineMemoryBytes(),
                             (run_dir / "config.toml").string());
  // a bf16 run resumed on a CPU without the bf16 products
  nn::CheckPrecisionAvailable(config.algo.worker.precision);
  if (fs::exists(run_dir / "summary.json")) {
    out << run_dir.string() << "\n";
    log.Line("run " + config.run.run_id + " is already finished (summary.json exists)");
    return TrainResult{0, run_dir.string()};
  }
  // the run it was, or none: an edited config or another build's messages are refused here
  setup->sealed = CheckRunSeal(run_dir.string(), config);
  setup->resuming = true;
  return MissingProgram(programs, log);
}

// The longest file a run directory holds, relative to it.
constexpr const char* kLongestRunFile = "checkpoints/latest.ckpt.new.damaged";

// Refuses a run directory whose path, with the longest file it will hold, is over the system's
// limits: found before the directory exists, not by a write that fails once it does.
void CheckRunDirFits(const fs::path& run_dir) {
  const fs::path absolute = fs::absolute(run_dir);
  const size_t path_max = PATH_MAX - 1;
  const size_t longest = absolute.string().size() + 1 + std::string(kLongestRunFile).size();
  CHER_THROW_UNLESS(longest <= path_max, "the run directory '", absolute.string(), "' is ",
                    absolute.string().size(), " characters: with its files (", kLongestRunFile,
                    ") it would pass the system's path limit of ", path_max,
                    "; choose a shorter --out");
  for (const fs::path& part : absolute) {
    CHER_THROW_UNLESS(part.string().size() <= NAME_MAX, "the run directory's path holds a name of ",
                      part.string().size(), " characters, over the system's limit of ", NAME_MAX,
                      "; choose a shorter --out");
  }
}

// Phase 1, a new run: its config resolved from the request, its directory claimed.
std::optional<TrainResult> SetUpNewRun(const TrainRequest& request, const TrainOptions& options,
                                       const SpecProvider& specs, const Programs& programs,
                                       RunSetup* setup, EventLog& log) {
  config::RunConfig& config = setup->config;
  config = ResolveTrainConfig(request, FindConfigsDir(), specs);
  if (config.learner.threads == 0) {
    config.learner.threads = config::AutoLearnerThreads(options.concurrent_runs);
  }
  config::CheckLearnerThreads(config);
  config.run.run_id =
      options.run_id.empty() ? config::MakeRunId(config, RandomBits()) : options.run_id;
  if (auto missing = MissingProgram(programs, log)) return missing;
  if (!options.transfer_worker.empty()) {
    // checked before the run directory exists, so a bad file leaves nothing behind
    CHER_THROW_UNLESS(fs::is_regular_file(options.transfer_worker), "--transfer-worker '",
                      options.transfer_worker, "' is not a file");
    // a run's kept policy, or a learner checkpoint
    if (rl::IsPolicyFile(options.transfer_worker)) {
      const rl::PolicyFile kept = rl::ReadPolicyFile(options.transfer_worker);
      CHER_THROW_UNLESS(!kept.worker.empty(), "--transfer-worker '", options.transfer_worker,
                        "' keeps no goal-conditioned worker: it was written by ", kept.algo);
    } else {
      rl::CheckpointFile::Read(options.transfer_worker);
    }
    // the run's config names the checkpoint, so learner and actors share one config hash
    config.algo.transfer_worker = fs::absolute(options.transfer_worker).string();
  }
  setup->run_dir = fs::path(options.out) / config.run.run_id;
  const fs::path& run_dir = setup->run_dir;
  CheckRunDirFits(run_dir);
  fs::create_directories(options.out);
  // mkdir is the claim: an existing directory is never overwritten
  if (::mkdir(run_dir.c_str(), 0755) != 0) {
    CHER_THROW_UNLESS(errno != EEXIST, "run directory '", run_dir.string(),
                      "' already exists; a run directory is never overwritten (continue it "
                      "with --resume)");
    CHER_THROW_UNLESS(false, "cannot create run directory '", run_dir.string(),
                      "': ", std::strerror(errno));
  }
  setup->run_lock = DirectoryLock::Acquire((run_dir / "run.lock").string(), LockRole(options));
  return std::nullopt;
}

// Phase 2: a port of our own, held until we return (the config's port is the first one tried),
// recorded in config.toml; the run's log opened. @returns the run's LCM URL.
std::string ClaimPort(RunSetup& setup, const TrainOptions& options, std::optional<PortLock>* port,
                      std::ostream& out, EventLog& log) {
  config::RunConfig& config = setup.config;
  const int first_port = UrlPort(config.run.lcm_url);
  *port = PortLock::Acquire(first_port, options.port_range, options.port_lock_dir);
  CHER_THROW_UNLESS(port->has_value(), "no free LCM port in [", first_port, ", ",
                    first_port + options.port_range, "): every lock in ", options.port_lock_dir,
                    " is held");
  const std::string url = UrlWithPort(config.run.lcm_url, (*port)->port());
  if (!setup.resuming || url != config.run.lcm_url || setup.config_changed) {
    config.run.lcm_url = url;
    WriteFileAtomically((setup.run_dir / "config.toml").string(), config::ToToml(config));
  }
  out << setup.run_dir.string() << "\n" << std::flush;
  fs::create_directories(setup.run_dir / "logs");
  log.Open(setup.run_dir / "logs" / "coordinator.log");
  if (!setup.sealed) {
    // a new run, or one started before runs were sealed: from here on it is this run
    if (setup.resuming) {
      log.Line("run " + config.run.run_id + " started before runs were sealed; its " +
               kRunSealFile + " is written now, from its config.toml as it stands");
    }
    WriteRunSeal(setup.run_dir.string(), config);
    setup.sealed = true;
  }
  log.Line(std::string(setup.resuming ? "resuming " : "starting ") + config.run.run_id + " on " +
           url);
  for (const std::string& note : config::PaperRangeNotes(config)) log.Line("note: " + note);
  return url;
}

// Phase 3: the learner, the training actors, the evaluator and the logger, supervised.
// @returns the training actors' names.
std::vector<std::string> StartProcesses(const RunSetup& setup, const Programs& programs,
                                        const std::string& url, const TrainOptions& options,
                                        Supervisor& supervisor) {
  const fs::path& run_dir = setup.run_dir;
  const std::string config_path = (run_dir / "config.toml").string();
  auto log_of = [&](const std::string& name) {
    return (run_dir / "logs" / (name + ".log")).string();
  };
  auto child = [&](const std::string& name, std::vector<std::string> argv) {
    return RunProcessSpec(name, std::move(argv), log_of(name), options.max_restarts);
  };
  const std::vector<std::string> learner_argv = {programs.learner, "--config",
                                                 config_path,      "--run-dir",
                                                 run_dir.string(), "--run-lock-held-by-parent"};
  ChildSpec learner = child("learner", learner_argv);
  if (setup.resuming && HasCheckpoint(run_dir)) learner.argv.push_back("--resume");
  // a restarted learner continues from its newest checkpoint, when it has written one
  learner.restart_argv = [learner_argv, run_dir] {
    std::vector<std::string> argv = learner_argv;
    if (HasCheckpoint(run_dir)) argv.push_back("--resume");
    return argv;
  };
  // a learner that cannot start will not start on a retry either (util/process.h)
  learner.final_exit_codes = {kExitUsage, kExitWillRecur};
  supervisor.Start(learner);

  std::vector<std::string> actor_names;
  for (int i = 0; i < setup.config.run.actors; ++i) {
    actor_names.push_back(TrainingActorName(i));
    supervisor.Start(TrainingActorSpec(programs.actor, config_path, i, log_of(actor_names.back()),
                                       options.max_restarts));
  }
  if (setup.config.eval.enabled) {
    supervisor.Start(
        child("eval", {programs.actor, "--config", config_path, "--actor-id", "0", "--eval"}));
  }
  if (options.log) {
    // -l is broken in LCM 1.3.1 (--lcm-url= works); SIGINT drops what is buffered, so flush often
    const std::string log_file = (run_dir / "log.lcm").string();
    std::vector<std::string> argv = {options.lcm_logger, "--lcm-url=" + url, "--flush-interval=100",
                                     "--quiet"};
    ChildSpec logger = child("logger", argv);
    logger.unblocks_stop_signals = false;  // not a cher program
    if (fs::exists(log_file)) logger.argv.push_back("--append");
    logger.argv.push_back(log_file);
    argv.push_back("--append");
    argv.push_back(log_file);
    logger.restart_argv = [argv] { return argv; };
    supervisor.Start(logger);
  }
  return actor_names;
}

// How the supervision loop ended.
enum class End { kFinished, kEarly, kFailed, kInterrupted };
struct Outcome {
  End end = End::kFailed;
  std::string stop_reason;
  bool cause_recurs = false;  // the learner failed in a way a restart meets again
};

// Whether the learner still writes progress.csv: a learner process that runs but has written
// no row for longer than its actors wait for it (actor.learner_timeout_s) is stalled (stopped,
// deadlocked, swapped out), and would otherwise have its actors spend their restarts waiting.
class LearnerWatch {
 public:
  LearnerWatch(const fs::path& run_dir, double timeout_s)
      : progress_(run_dir / "progress.csv"), timeout_s_(timeout_s) {}

  // the seconds the running learner has been silent, once that is over the timeout
  std::optional<double> Stalled(const ChildStatus& learner) {
    const double now = MonotonicSeconds();
    std::error_code ec;
    const auto written = fs::last_write_time(progress_, ec);
    // a new start, or a new row, is a sign of life
    if (learner.starts != starts_ || (!ec && written != written_)) {
      starts_ = learner.starts;
      if (!ec) written_ = written;
      alive_at_ = now;
    }
    if (learner.state != ChildState::kRunning) return std::nullopt;
    const double silent = now - alive_at_;
    return silent > timeout_s_ ? std::optional<double>(silent) : std::nullopt;
  }

 private:
  fs::path progress_;
  double timeout_s_;
  int starts_ = -1;
  fs::file_time_type written_{};
  double alive_at_ = 0;
};

// One look at the children and the run's files: the outcome, once the run must end.
std::optional<Outcome> CheckRun(const Supervisor& supervisor,
                                const std::vector<std::string>& actor_names,
                                const fs::path& run_dir, const TrainOptions& options,
                                LearnerWatch& watch, EventLog& log) {
  const ChildStatus& l = supervisor.status("learner");
  if (const std::optional<double> silent = watch.Stalled(l)) {
    char text[256];
    std::snprintf(text, sizeof text,
                  "the learner (pid %d) stalled: its process runs but has written nothing to "
                  "progress.csv for %.0f s, longer than its actors wait for it",
                  static_cast<int>(l.pid), *silent);
    log.Line(text);
    return Outcome{End::kFailed, text};
  }
  if (l.state == ChildState::kFinished) {
    return Outcome{End::kFinished,
                   FinishedLearnersStopReason((run_dir / "logs" / "learner.log").string())};
  }
  if (l.state == ChildState::kFailed) {
    const std::string learner_log = (run_dir / "logs" / "learner.log").string();
    log.Line("learner failed: " + l.last_exit_text + "; see " + learner_log);
    Outcome failed{End::kFailed, "learner failed: " + l.last_exit_text};
    failed.cause_recurs = WIFEXITED(l.last_status) && WEXITSTATUS(l.last_status) == kExitWillRecur;
    if (const auto why = LastErrorLine(learner_log)) {
      log.Line("learner: " + *why);
      failed.stop_reason += ": " + *why;
    }
    return failed;
  }
  bool any_actor = false;
  for (const std::string& name : actor_names) {
    // an actor that exited 0 was told to stop by the learner, which is about to finish
    any_actor |= supervisor.status(name).state != ChildState::kFailed;
  }
  if (!any_actor) {
    log.Line("every training actor has failed; see " + (run_dir / "logs").string());
    return Outcome{End::kFailed, "every training actor has failed"};
  }
  if (StopRequested()) return Outcome{End::kInterrupted, "interrupted"};
  if (options.stop_at_eval_success) {
    const CsvTable eval = CsvTable::Read((run_dir / "eval.csv").string());
    const std::optional<double> success = eval.Last("success_rate");
    if (success && *success >= *options.stop_at_eval_success) {
      char text[128];
      std::snprintf(text, sizeof text, "eval success %.3f >= %.3f", *success,
                    *options.stop_at_eval_success);
      return Outcome{End::kEarly, text};
    }
  }
  return std::nullopt;
}

// Phase 4: supervise until the learner is done, fails, the user stops us, or evaluation is good
// enough; pids.json kept current meanwhile, progress shown.
Outcome Supervise(Supervisor& supervisor, const std::vector<std::string>& actor_names,
                  const fs::path& run_dir, int port, const EarlierSegments& earlier, double started,
                  double learner_timeout_s, const TrainOptions& options, EventLog& log) {
  const double progress_s =
      options.progress_s > 0 ? options.progress_s : (options.terminal ? 1.0 : 30.0);
  double next_progress = MonotonicSeconds() + std::min(progress_s, 2.0);
  double next_pids = 0;
  LearnerWatch watch(run_dir, learner_timeout_s);
  while (true) {
    bool changed = false;
    for (const ChildEvent& event : supervisor.Poll()) {
      log.Line(event.name + ": " + event.what);
      changed = true;
    }
    const double now = MonotonicSeconds();
    if (changed || now >= next_pids) {
      try {
        WritePidsJson(run_dir.string(), port, earlier.wall_s + now - started, supervisor.statuses(),
                      "", earlier);
      } catch (const IoError& e) {
        // a full disk: stop the run the polite way, so the learner can still flush
        log.Line(std::string("error: ") + e.what() + "; stopping the run");
        return Outcome{End::kFailed, e.what()};
      }
      next_pids = now + 5.0;
    }
    if (std::optional<Outcome> outcome =
            CheckRun(supervisor, actor_names, run_dir, options, watch, log)) {
      return *outcome;
    }
    if (now >= next_progress) {
      log.Progress(ProgressLine(ReadRunSnapshot(run_dir.string())));
      next_progress = now + progress_s;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

// Phase 5: wind down. Actors stop by themselves after the learner's stop; otherwise we stop
// them; the logger last, so it heard the whole run.
void WindDown(const Outcome& outcome, Supervisor& supervisor, const TrainOptions& options,
              EventLog& log) {
  auto not_logger = [](const std::string& name) { return name != "logger"; };
  if (outcome.end == End::kFinished) {
    if (!supervisor.WaitFor(not_logger, options.actor_exit_s)) {
      log.Line("actors still running " + std::to_string(options.actor_exit_s) +
               " s after the learner finished; stopping them");
    }
  } else {
    if (outcome.end == End::kEarly) log.Line("stopping: " + outcome.stop_reason);
    if (outcome.end == End::kInterrupted) log.Line("interrupted; stopping the run");
  }
  for (const ChildStatus& s : supervisor.statuses()) {
    if (s.name != "logger") supervisor.Stop(s.name, options.stop_grace_s);
  }
  if (options.log) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    supervisor.Stop("logger", options.stop_grace_s, SIGINT);
  }
}

// Phase 6: the summary marks the run finished; the report is drawn from its files.
// @returns the exit code: 1 for a run that ended without the final evaluation it owed.
int Finish(const RunSetup& setup, const Outcome& outcome, double wall_s,
           const EarlierSegments& earlier, const Supervisor& supervisor,
           const TrainOptions& options, std::ostream& out, EventLog& log) {
  const std::string run_dir = setup.run_dir.string();
  std::string stop_reason = outcome.stop_reason;
  const bool owed_final = setup.config.eval.enabled && outcome.end == End::kFinished;
  if (owed_final && !ReadRunSnapshot(run_dir).has_final_eval) {
    stop_reason += "; no final evaluation (eval.csv has no row at step " +
                   std::to_string(setup.config.run.steps) + ": see logs/eval.log)";
    log.Line("run " + setup.config.run.run_id + " ended without its final evaluation");
  }
  WriteSummaryJson(run_dir, setup.config, wall_s, supervisor.statuses(), stop_reason, earlier);
  const RunSnapshot final_state = ReadRunSnapshot(run_dir);
  std::string report_path;
  if (options.report) {
    try {
      report_path = WriteReport(run_dir);
    } catch (const std::exception& e) {
      log.Line(std::string("report not drawn: ") + e.what());
    }
  }
  const bool final_missing = owed_final && !final_state.has_final_eval;
  out << "finished " << setup.config.run.run_id << " (" << stop_reason
      << "): " << Decimal(final_state.steps, 0) << " steps in " << FormatDuration(wall_s);
  if (final_missing) {
    out << ", no final evaluation";
  } else {
    out << ", final eval success " << Decimal(final_state.eval_success, 3) << ", eval return "
        << Decimal(final_state.eval_return, 3);
  }
  out << ", return_mean100 " << Decimal(final_state.return_mean100, 3) << "\n"
      << "summary: " << (setup.run_dir / "summary.json").string() << "\n";
  if (!report_path.empty()) out << "report: " << report_path << "\n";
  return final_missing ? kExitFailure : 0;
}

}  // namespace

TrainResult Train(const TrainRequest& request, const TrainOptions& options,
                  const SpecProvider& specs, std::ostream& out, std::ostream& err) {
  EventLog log(err, options.terminal);
  const double started = MonotonicSeconds();
  const Programs programs = FindPrograms(options);
  RunSetup setup;
  try {
    // 1. the configuration and the run directory; any error here is a bad argument or config
    const std::optional<TrainResult> ended =
        options.resume_dir.empty() ? SetUpNewRun(request, options, specs, programs, &setup, log)
                                   : SetUpResume(options, programs, &setup, out, log);
    if (ended) return *ended;
  } catch (const std::exception& e) {
    log.Line(std::string("error: ") + e.what());
    return TrainResult{2, ""};
  }
  TrainResult result{1, setup.run_dir.string()};
  try {
    std::optional<PortLock> port;
    const std::string url = ClaimPort(setup, options, &port, out, log);  // 2.
    Supervisor supervisor;
    const std::vector<std::string> actors =
        StartProcesses(setup, programs, url, options, supervisor);  // 3.
    const ScopedStopSignals signals;
    const EarlierSegments earlier = ReadEarlierSegments(setup.run_dir.string());
    const double wall_before = earlier.wall_s;
    const Outcome outcome = Supervise(
        supervisor, actors, setup.run_dir, port->port(), earlier, started,
        // a progress row comes every log interval: silence is counted in those too
        std::max(setup.config.actor.learner_timeout_s, 3 * setup.config.learner.log_interval_s),
        options, log);  // 4.
    log.ClearProgress();
    WindDown(outcome, supervisor, options, log);  // 5.
    const double wall_s = wall_before + MonotonicSeconds() - started;
    try {
      WritePidsJson(setup.run_dir.string(), port->port(), wall_s, supervisor.statuses(),
                    outcome.stop_reason, earlier);
    } catch (const IoError& e) {
      log.Line(std::string("error: ") + e.what() + " (pids.json keeps its last state)");
    }
    if (outcome.end == End::kFailed || outcome.end == End::kInterrupted) {
      // a resume meets the same failure until its cause (the learner's line above) is mended
      log.Line("run " + setup.config.run.run_id + " not finished; " +
               (outcome.cause_recurs
                    ? "once the learner's reason above is mended, continue it with: "
                    : "continue it with: ") +
               "cher-coordinator train --resume " + setup.run_dir.string());
      return result;
    }
    result.exit_code =
        Finish(setup, outcome, wall_s, earlier, supervisor, options, out, log);  // 6.
    return result;
  } catch (const std::exception& e) {
    log.Line(std::string("error: ") + e.what());
    // a new run that never wrote its config is no run: its directory (the lock, perhaps logs/)
    // goes, so no half-made run directory is left to be resumed
    std::error_code ec;
    if (!setup.resuming && !fs::exists(setup.run_dir / "config.toml", ec)) {
      fs::remove_all(setup.run_dir, ec);
    }
    return result;
  }
}

}  // namespace cher::coordinator
