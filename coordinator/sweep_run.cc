// `cher-coordinator sweep`: the points of a sweep file run as forked `train`s under the
// Supervisor, as many at once as allowed, cooperation points after their HRL references; then
// results.csv and the report. Its phases: load, (plan), run, merge.
#include <csignal>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/config/toml_text.h"
#include "common/rl/policy_file.h"
#include "common/util/atomic_file.h"
#include "common/util/check.h"
#include "common/util/dir_lock.h"
#include "common/util/process.h"
#include "common/util/supervisor.h"
#include "coordinator/evaluate.h"
#include "coordinator/report.h"
#include "coordinator/sweep.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

// How long a run may take to stop after the sweep is interrupted (its learner checkpoints, its
// actors and logger stop) before it is killed.
constexpr double kRunStopGraceS = 600;

// How many runs at once: --max-parallel, or the default.
int Parallelism(const SweepOptions& options) {
  return options.max_parallel > 0 ? options.max_parallel : DefaultMaxParallel();
}

struct SweepPlan {
  std::string dir;
  SweepSpec spec;
  std::vector<SweepPoint> points;
  std::map<std::string, std::string> ids;  // point key → run id
};

// Phase 1: the sweep file read, expanded and matched to the sweep directory's run ids.
// @throws cher::Error (a bad sweep file or option: exit code 2)
SweepPlan LoadPlan(const std::string& sweep_file, const SweepOptions& options,
                   const SpecProvider& specs) {
  SweepPlan plan;
  plan.dir = options.out;
  CHER_THROW_UNLESS(!plan.dir.empty(), "sweep: --out DIR is required (the sweep directory)");
  const std::string text = config::ReadTextFile(sweep_file, "sweep file");
  plan.spec = ParseSweep(text, sweep_file);
  plan.points = ExpandSweep(plan.spec);
  // an array index off by one must not run nothing, or every point
  const auto count = static_cast<int>(plan.points.size());
  CHER_THROW_UNLESS(
      !options.only_point || (*options.only_point >= 0 && *options.only_point < count), "--point ",
      options.only_point.value_or(0), " is out of range: the sweep has ", count, " points, 0 to ",
      count - 1);
  PrepareSweepDir(plan.dir, text, plan.spec);
  plan.ids = AssignRunIds(plan.dir, plan.points);
  fs::create_directories(fs::path(plan.dir) / "logs");
  fs::create_directories(fs::path(plan.dir) / "points");
  // every point's config as its run would resolve it, before any starts
  if (!options.merge_only) {
    CheckPointConfigs(plan.dir, plan.spec, plan.points, plan.ids, specs, Parallelism(options),
                      options.only_point);
  }
  return plan;
}

void PrintPlan(const SweepPlan& plan, std::ostream& out) {
  int references = 0;
  for (const SweepPoint& p : plan.points) references += p.reference;
  out << "points " << plan.points.size() << "\nreferences " << references << "\n";
  for (size_t i = 0; i < plan.points.size(); ++i) {
    out << i << " " << plan.points[i].key << " " << plan.ids.at(plan.points[i].key) << "\n";
  }
}

// Phase 2: the points' runs, each a child of one Supervisor named by its run id.
class PointRunner {
 public:
  PointRunner(const SweepPlan& plan, const SweepOptions& options, const SpecProvider& specs,
              std::ostream& err)
      : plan_(plan), options_(options), specs_(specs), err_(err) {}

  // @returns the runs that failed or could not start, or nullopt when interrupted
  std::optional<int> Run() {
    SelectPending();
    parallel_ = Parallelism(options_);
    err_ << "cher: sweep " << plan_.dir << ": " << plan_.points.size() << " points, "
         << pending_.size() << " to run, at most " << parallel_ << " at once\n";
    const ScopedStopSignals signals;
    while (!pending_.empty() || !running_.empty()) {
      if (ScopedStopSignals::requested()) {
        supervisor_.StopAll(kRunStopGraceS, SIGTERM);
        err_ << "cher: sweep interrupted; run it again to resume\n";
        return std::nullopt;
      }
      ReapFinished();
      StartReady();
      if (Stuck()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return failed_;
  }

 private:
  const std::string& IdOf(size_t index) const { return plan_.ids.at(plan_.points[index].key); }

  // all points, or the one of a cluster array task, less those already finished
  void SelectPending() {
    for (size_t i = 0; i < plan_.points.size(); ++i) {
      if (options_.only_point && static_cast<int>(i) != *options_.only_point) continue;
      if (ActionFor(plan_.dir, IdOf(i)) == PointAction::kSkip) {
        err_ << "cher: " << plan_.points[i].key << ": finished (" << IdOf(i) << "), skipped\n";
        continue;
      }
      pending_.push_back(i);
    }
  }

  void ReapFinished() {
    for (const ChildEvent& event : supervisor_.Poll()) {
      const auto found = running_.find(event.name);
      if (found == running_.end()) continue;
      const SweepPoint& p = plan_.points[found->second];
      const ChildStatus& status = supervisor_.status(event.name);
      const bool ok = status.state == ChildState::kFinished;
      err_ << "cher: " << p.key << " (" << event.name << "): "
           << (ok ? "finished"
                  : "failed, " + DescribeWaitStatus(status.last_status) + "; see " +
                        (fs::path(plan_.dir) / "logs" / (event.name + ".log")).string())
           << "\n";
      if (!ok) {
        ++failed_;
        if (p.reference) failed_envs_.insert(p.env);
      }
      running_.erase(found);
    }
  }

  // starts what is ready, in order, while there is room
  void StartReady() {
    for (size_t q = 0; q < pending_.size() && static_cast<int>(running_.size()) < parallel_;) {
      const SweepPoint& p = plan_.points[pending_[q]];
      std::optional<double> j;
      std::string reference;
      if (p.coop_ratio && !ReferenceReady(p, &j, &reference)) {
        if (dropped_) {
          pending_.erase(pending_.begin() + static_cast<long>(q));
          dropped_ = false;
        } else {
          ++q;  // its references are still running (or not yet started: they come first)
        }
        continue;
      }
      Start(pending_[q], j, reference);
      pending_.erase(pending_.begin() + static_cast<long>(q));
    }
  }

  // whether a cooperation point's HRL reference J is known (into *j); a point that can never
  // start is counted failed and marked dropped_
  bool ReferenceReady(const SweepPoint& p, std::optional<double>* j, std::string* reference) {
    auto drop = [&](const std::string& why) {
      err_ << "cher: " << p.key << ": " << why << "\n";
      ++failed_;
      dropped_ = true;
      return false;
    };
    if (failed_envs_.count(p.env)) return drop("not started, its HRL reference runs failed");
    try {
      *j = SweepReferenceJ(plan_.dir, plan_.spec, plan_.points, plan_.ids, p.env, reference);
    } catch (const std::exception& e) {
      return drop(e.what());
    }
    if (j->has_value()) return true;
    if (options_.only_point) return drop("its HRL reference runs have not finished");
    return false;
  }

  void Start(size_t index, const std::optional<double>& j, const std::string& reference) {
    const SweepPoint& p = plan_.points[index];
    const std::string& id = IdOf(index);
    TrainOptions train = options_.train;
    train.out = plan_.dir;
    train.run_id = id;
    train.terminal = false;
    train.concurrent_runs = parallel_;
    TrainRequest request;
    if (ActionFor(plan_.dir, id) == PointAction::kResume) {
      train.resume_dir = (fs::path(plan_.dir) / id).string();
      err_ << "cher: " << p.key << ": resuming " << id << "\n";
    } else {
      // a run directory claimed by a train that died before writing its config is empty
      std::error_code ec;
      fs::remove(fs::path(plan_.dir) / id, ec);
      const fs::path config = fs::path(plan_.dir) / "points" / (id + ".toml");
      WriteFileAtomically(config.string(), PointConfigText(plan_.spec, p, j, reference));
      request.config_file = config.string();
      err_ << "cher: " << p.key << ": starting " << id << "\n";
    }
    ChildSpec spec;
    spec.name = id;
    spec.log_path = (fs::path(plan_.dir) / "logs" / (id + ".log")).string();
    // `train` in this binary, so the same environments and runtime as the sweep's
    const SpecProvider& specs = specs_;
    spec.body = [request, train, &specs] {
      const TrainResult result = Train(request, train, specs, std::cout, std::cerr);
      if (result.exit_code != 0) return result.exit_code;
      // the common final evaluation, as each run finishes
      EvaluateOptions evaluate;
      evaluate.dir = result.run_dir;
      evaluate.jobs = 1;
      evaluate.bin_dir = train.bin_dir;
      return EvaluateRuns(evaluate, std::cout, std::cerr);
    };
    supervisor_.Start(std::move(spec));
    running_[id] = index;
  }

  // nothing runs and nothing can start: cooperation points wait on references that are not
  // part of this invocation
  bool Stuck() {
    if (!running_.empty() || pending_.empty()) return false;
    for (size_t i : pending_) {
      if (!plan_.points[i].coop_ratio) return false;
    }
    err_ << "cher: " << pending_.size()
         << " cooperation points wait for reference runs that did not finish\n";
    failed_ += static_cast<int>(pending_.size());
    return true;
  }

  const SweepPlan& plan_;
  const SweepOptions& options_;
  const SpecProvider& specs_;
  std::ostream& err_;
  Supervisor supervisor_;
  int parallel_ = 1;
  std::vector<size_t> pending_;            // point indices, in order
  std::map<std::string, size_t> running_;  // run id → point index
  std::set<std::string> failed_envs_;      // envs whose references failed
  int failed_ = 0;
  bool dropped_ = false;  // ReferenceReady's point can never start
};

// The common final evaluation of the sweep's finished runs that keep a policy but have none
// (they finished before it was made, or in a sweep that was stopped): several at once.
// @returns how many failed.
int EvaluateMissing(const SweepPlan& plan, const SweepOptions& options, std::ostream& out,
                    std::ostream& err) {
  int failed = 0;
  for (const SweepPoint& p : plan.points) {
    const fs::path run = fs::path(plan.dir) / plan.ids.at(p.key);
    if (!fs::exists(run / "summary.json") || !fs::exists(run / rl::kPolicyFileName) ||
        fs::exists(run / "final_eval.csv")) {
      continue;
    }
    EvaluateOptions evaluate;
    evaluate.dir = run.string();
    evaluate.bin_dir = options.train.bin_dir;
    failed += EvaluateRuns(evaluate, out, err) != 0;
  }
  return failed;
}

// Phase 3: results.csv and the report from every finished run. @returns the exit code.
int Merge(const SweepPlan& plan, int failed, std::ostream& out, std::ostream& err) {
  const int rows = WriteResultsCsv(plan.dir, plan.points, plan.ids);
  out << "results: " << (fs::path(plan.dir) / "results.csv").string() << " (" << rows << " of "
      << plan.points.size() << " runs finished)\n";
  if (rows > 0) {
    try {
      out << "report: " << WriteReport(plan.dir) << "\n";
    } catch (const std::exception& e) {
      err << "cher: report not drawn: " << e.what() << "\n";
      return 1;
    }
  }
  return failed ? 1 : 0;
}

}  // namespace

int RunSweep(const std::string& sweep_file, const SweepOptions& options, const SpecProvider& specs,
             std::ostream& out, std::ostream& err) {
  SweepPlan plan;
  try {
    plan = LoadPlan(sweep_file, options, specs);
  } catch (const std::exception& e) {
    err << "cher: error: " << e.what() << "\n";
    return 2;
  }
  if (options.plan_only) {
    PrintPlan(plan, out);
    return 0;
  }
  // one sweep at a time on a sweep directory (a second would take the first's running points
  // for failed ones); a cluster array task runs one point, which its run's own lock guards
  std::optional<DirectoryLock> sweep_lock;
  if (!options.only_point) {
    try {
      sweep_lock = DirectoryLock::Acquire((fs::path(plan.dir) / "sweep.lock").string(),
                                          "cher-coordinator sweep");
    } catch (const std::exception& e) {
      err << "cher: error: " << e.what() << "\n";
      return 2;
    }
  }
  int failed = 0;
  if (!options.merge_only) {
    const std::optional<int> run_failed = PointRunner(plan, options, specs, err).Run();
    if (!run_failed) return 1;  // interrupted
    failed = *run_failed;
  }
  // a single array task leaves the merge to the merge job
  if (options.only_point) return failed ? 1 : 0;
  failed += EvaluateMissing(plan, options, out, err);
  return Merge(plan, failed, out, err);
}

}  // namespace cher::coordinator
