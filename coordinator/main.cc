// cher-coordinator: runs, sweeps, supervision, results and reports (DESIGN.md §4).
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <set>
#include <string>

#include <CLI/CLI.hpp>

#include "common/envs/registry.h"
#include "common/rl/config.h"
#include "common/util/check.h"
#include "common/util/process.h"
#include "coordinator/actor_host.h"
#include "coordinator/evaluate.h"
#include "coordinator/ledger.h"
#include "coordinator/report.h"
#include "coordinator/run_setup.h"
#include "coordinator/status.h"
#include "coordinator/sweep.h"
#include "coordinator/train.h"

namespace {

using namespace cher::coordinator;

const char* const kSubcommands =
    "train, actors, sweep, report, status, evaluate, ledger, quickstart";

// A CLI11 check that the text is a whole number that fits T in [lo, hi]: out-of-range numbers
// are errors, never clamped or wrapped (CLI11 alone turns 99999999999999999999 into INT64_MAX).
template <typename T>
CLI::Validator WholeNumberIn(T lo, T hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        T value{};
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (ec == std::errc::result_out_of_range ||
            (ec == std::errc{} && ptr == end && (value < lo || value > hi))) {
          return "'" + text + "' is out of range [" + std::to_string(lo) + ", " +
                 std::to_string(hi) + "]";
        }
        if (ec != std::errc{} || ptr != end) return "'" + text + "' is not a whole number";
        return {};
      },
      "INT in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

// A CLI11 check that a number is finite and within [lo, hi].
CLI::Validator FiniteIn(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        double value = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (ec != std::errc{} || ptr != end || !std::isfinite(value)) {
          return "'" + text + "' is not a finite number";
        }
        if (value < lo || value > hi) {
          return "'" + text + "' is outside [" + std::to_string(lo) + ", " + std::to_string(hi) +
                 "]";
        }
        return {};
      },
      "NUMBER");
}

// the train flags shared by train and quickstart
struct TrainFlags {
  std::string config_file;
  std::string env;
  std::string algo;
  uint64_t seed = 0;
  double lambda = 0;
  double delta = 0;
  double coop_ratio = 0;
  std::string reference;
  int actors = 0;
  int64_t steps = 0;
  std::vector<std::string> sets;
  CLI::Option* env_opt = nullptr;
  CLI::Option* algo_opt = nullptr;
  CLI::Option* seed_opt = nullptr;
  CLI::Option* lambda_opt = nullptr;
  CLI::Option* delta_opt = nullptr;
  CLI::Option* coop_opt = nullptr;
  CLI::Option* actors_opt = nullptr;
  CLI::Option* steps_opt = nullptr;
  CLI::Option* config_opt = nullptr;
  CLI::Option* set_opt = nullptr;

  TrainRequest Request() const {
    TrainRequest r;
    r.config_file = config_file;
    if (*env_opt) r.env = env;
    if (*algo_opt) r.algo = algo;
    if (*seed_opt) r.seed = seed;
    if (*lambda_opt) r.lambda = lambda;
    if (*delta_opt) r.delta = delta;
    if (*coop_opt) r.coop_ratio = coop_ratio;
    r.reference = reference;
    if (*actors_opt) r.actors = actors;
    if (*steps_opt) r.steps = steps;
    r.sets = sets;
    return r;
  }

  bool AnyConfigFlag() const {
    return *env_opt || *algo_opt || *seed_opt || *lambda_opt || *delta_opt || *coop_opt ||
           *actors_opt || *steps_opt || *config_opt || *set_opt;
  }
};

void AddTrainFlags(CLI::App* app, TrainFlags* f) {
  f->config_opt = app->add_option("--config", f->config_file,
                                  "a run config (TOML) over the "
                                  "shipped configs/<env>-<algo>.toml")
                      ->check(CLI::ExistingFile);
  std::string env_names;
  for (const std::string& name : cher::envs::EnvironmentNames()) {
    env_names += (env_names.empty() ? "" : ", ") + name;
  }
  f->env_opt = app->add_option("--env", f->env, env_names);
  f->algo_opt = app->add_option("--algo", f->algo, "td3, hrl, cher, hiro, hac");
  f->seed_opt = app->add_option("--seed", f->seed, "random seed")
                    ->check(WholeNumberIn<uint64_t>(0, std::numeric_limits<uint64_t>::max()));
  f->lambda_opt = app->add_option("--lambda", f->lambda, "fixed λ (cher)")
                      ->check(FiniteIn(0.0, cher::rl::kMaxLambda));
  f->delta_opt = app->add_option("--delta", f->delta, "target δ of the dynamic λ (cher)")
                     ->check(FiniteIn(-1e12, 1e12));
  f->coop_opt = app->add_option("--coop-ratio", f->coop_ratio,
                                "cooperation ratio ρ: δ = (1 − ρ)·J of the --reference runs")
                    ->check(FiniteIn(0.0, 0.999999));
  auto* reference = app->add_option("--reference", f->reference,
                                    "HRL run directory (or a directory of them) giving J");
  f->lambda_opt->excludes(f->delta_opt)->excludes(f->coop_opt);
  f->delta_opt->excludes(f->coop_opt);
  f->coop_opt->needs(reference);
  reference->needs(f->coop_opt);
  f->actors_opt = app->add_option("--actors", f->actors, "training actors (eval actor is extra)")
                      ->check(WholeNumberIn<int>(1, 64));
  f->steps_opt = app->add_option("--steps", f->steps, "environment steps to train")
                     ->check(WholeNumberIn<int64_t>(1, cher::rl::kMaxSteps));
  f->set_opt = app->add_option("--set", f->sets, "override any key: section.key=value")
                   ->allow_extra_args(false);
}

int ParseErrorCode(const CLI::App& app, const CLI::ParseError& e) {
  const int code = app.exit(e);
  return code == 0 ? 0 : 2;
}

// One subcommand each: its options, added to the app, and what it does once parsed.
struct TrainCommand {
  TrainFlags flags;
  TrainOptions options;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("train", "train one run: learner, actors, eval actor");
    AddTrainFlags(app, &flags);
    app->add_option("--out", options.out, "parent of the run directory")->capture_default_str();
    app->add_flag("--log", options.log, "record the bus with lcm-logger into log.lcm");
    app->add_option("--resume", options.resume_dir, "continue this run directory")
        ->check(CLI::ExistingDirectory);
    app->add_option("--transfer-worker", options.transfer_worker,
                    "start the worker from this kept policy (policy.ckpt) or checkpoint, frozen");
    app->add_option("--max-restarts", options.max_restarts,
                    "restarts per process after abnormal exits")
        ->capture_default_str();
    app->add_option("--run-id", options.run_id, "use this run id (sweeps)")->group("");
  }
  int Run(bool terminal) {
    if (!options.resume_dir.empty() && flags.AnyConfigFlag()) {
      std::cerr << "cher-coordinator: --resume continues a run with its own config.toml; it "
                   "takes no config flags\n";
      return cher::kExitUsage;
    }
    options.terminal = terminal;
    return Train(flags.Request(), options, RegistrySpec, std::cout, std::cerr).exit_code;
  }
};

struct ActorsCommand {
  ActorHostOptions options;
  std::string ids;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand(
        "actors", "more training actors of a live run, on this host (docs/CLUSTER.md)");
    app->add_option("--config", options.config_path,
                    "the run's resolved config.toml, as the learner's host wrote it")
        ->required()
        ->check(CLI::ExistingFile);
    app->add_option("--ids", ids, "actor ids: a range A-B (both included) or a list 1,3,4")
        ->required();
    app->add_option("--logs", options.logs_dir,
                    "where actor-<id>.log go (default: actors-<host> beside the config file)");
    app->add_option("--max-restarts", options.max_restarts,
                    "restarts per actor after abnormal exits")
        ->capture_default_str()
        ->check(CLI::Range(0, 1000));
    app->add_option("--listen-s", options.listen_s,
                    "seconds to listen for the learner and for actors holding the ids (longer "
                    "than actor.heartbeat_period_s)")
        ->capture_default_str()
        ->check(FiniteIn(1.0, 600));
    app->add_option("--status-s", options.status_s, "seconds between status lines on stderr")
        ->capture_default_str()
        ->check(FiniteIn(0.1, 86400));
    app->footer(
        "Runs cher-actor --config FILE --actor-id I for each id on this host, supervised as "
        "train supervises its actors: an actor that exits abnormally is restarted (a new "
        "incarnation) up to --max-restarts times, its stderr appended to its log.\n"
        "First it listens on the config's LCM URL, starting nothing and making no folder when: "
        "no learner of the run is heard (the run is not live); a live actor of the run (its "
        "HEARTBEAT) holds one of the ids; the learner runs another config; or the URL has ttl=0 "
        "and the learner is on another host (named by its heartbeat, or, when nothing is heard, "
        "by the pids.json of the run directory the config sits in).\n"
        "It ends when the learner stops the run (the actors exit by themselves), when the "
        "learner has been silent for actor.learner_timeout_s (the actors give it up), when the "
        "actors have failed past their restarts, or on SIGINT, SIGTERM or SIGHUP, which stop "
        "the actors politely.\n"
        "Exit codes: 0 every actor ended because the learner stopped the run; 1 actors failed "
        "past their restarts, the learner fell silent, or a signal stopped them; 2 bad "
        "arguments, a config that cannot be read, a run that is not live, ids in use, or ttl=0 "
        "away from the learner's host.");
  }
  int Run() {
    try {
      options.ids = ParseActorIds(ids);
    } catch (const cher::Error& e) {
      std::cerr << "cher-coordinator actors: " << e.what() << "\n";
      return cher::kExitUsage;
    }
    return RunActorHost(options, std::cerr);
  }
};

struct SweepCommand {
  std::string file;
  SweepOptions options;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("sweep", "run a sweep: seeds × algos × λ/δ/ρ × envs");
    app->add_option("SWEEP", file, "the sweep file (TOML)")->required()->check(CLI::ExistingFile);
    app->add_option("--out", options.out, "the sweep directory")->required();
    app->add_option("--max-parallel", options.max_parallel,
                    "runs at once (default: cores / 2, at least 1)");
    app->add_flag("--log", options.train.log, "record each run's bus into its log.lcm");
    app->add_option("--point", options.only_point,
                    "run only point I (a cluster array task; see --plan)");
    app->add_flag("--merge-only", options.merge_only, "write results.csv and the report only");
    app->add_flag("--plan", options.plan_only, "bind points to run ids and list them; run nothing");
  }
  int Run() {
    options.train.terminal = false;
    return RunSweep(file, options, RegistrySpec, std::cout, std::cerr);
  }
};

struct ReportCommand {
  std::vector<std::string> dirs;
  std::string out;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("report", "plots and a table for a run or a sweep");
    app->add_option("DIR", dirs,
                    "a run or sweep directory; several (two sweeps to compare) report their "
                    "runs together, into --out")
        ->required()
        ->check(CLI::ExistingDirectory);
    app->add_option("--out", out, "the folder to write the report into (default: DIR/report)");
  }
  int Run() const {
    std::cout << "report: " << WriteReport(dirs, out) << "\n";
    return 0;
  }
};

struct EvaluateCommand {
  EvaluateOptions options;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand(
        "evaluate",
        "play each finished run's kept policy on its task's common episode set into "
        "final_eval.csv");
    app->add_option("DIR", options.dir, "a run or sweep directory")->required();
    app->add_option("--episodes", options.episodes,
                    "episodes per target (default 100; 20 on the traffic tasks)")
        ->check(CLI::Range(1, 100000));
    app->add_option("--jobs", options.jobs, "runs evaluated at once (default: the CPUs)")
        ->check(CLI::Range(1, 1024));
  }
  int Run() const { return EvaluateRuns(options, std::cout, std::cerr); }
};

struct LedgerCommand {
  std::string file;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand(
        "ledger",
        "docs/RESULTS.md's claim ledger from the committed results (results/ledger.toml)");
    app->add_option("FILE", file, "the ledger; its sweeps are folders beside it")
        ->required()
        ->check(CLI::ExistingFile);
  }
  int Run() const {
    std::cout << LedgerTable(file, std::filesystem::path(file).parent_path().string());
    return 0;
  }
};

struct StatusCommand {
  std::string dir = "runs";
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("status", "what runs where, steps/s, return, ETA");
    app->add_option("DIR", dir, "a run, a sweep or a directory of runs")->capture_default_str();
  }
  int Run() const {
    PrintStatus(dir, std::cout);
    return 0;
  }
};

struct QuickstartCommand {
  TrainOptions options;
  double target_success = 0.8;
  int64_t steps = 0;
  CLI::Option* steps_opt = nullptr;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("quickstart", "CHER on point-maze, 2 actors and an eval actor");
    app->add_option("--out", options.out, "parent of the run directory")->capture_default_str();
    app->add_option("--target-success", target_success, "stop at this eval success rate")
        ->capture_default_str();
    steps_opt = app->add_option("--steps", steps, "step cap (default: the shipped config's)");
  }
  int Run(bool terminal) {
    TrainRequest request;
    request.env = "point-maze";
    request.algo = "cher";
    request.actors = 2;
    request.sets = {"eval.enabled=true"};
    if (*steps_opt) request.steps = steps;
    options.stop_at_eval_success = target_success;
    options.terminal = terminal;
    std::cerr << "cher: quickstart: CHER on point-maze with a learner, 2 actors and an eval "
                 "actor, until eval success >= "
              << target_success << " or the step cap\n";
    const TrainResult result = Train(request, options, RegistrySpec, std::cout, std::cerr);
    if (result.exit_code == 0) {
      std::cout << "quickstart done: the report is in " << result.run_dir << "/report/\n";
    }
    return result.exit_code;
  }
};

}  // namespace

int main(int argc, char** argv) {
  // an unknown subcommand lists the known ones (DESIGN.md §4)
  static const std::set<std::string> known = {"train",  "actors",   "sweep",  "report",
                                              "status", "evaluate", "ledger", "quickstart"};
  if (argc >= 2 && argv[1][0] != '-' && known.count(argv[1]) == 0) {
    std::cerr << "cher-coordinator: unknown subcommand '" << argv[1] << "'; known: " << kSubcommands
              << "\n";
    return cher::kExitUsage;
  }
  CLI::App app{"cher-coordinator: runs, sweeps, supervision, results and reports"};
  app.require_subcommand(1);
  const bool terminal = ::isatty(STDERR_FILENO) != 0;
  TrainCommand train;
  ActorsCommand actors;
  SweepCommand sweep;
  ReportCommand report;
  StatusCommand status;
  EvaluateCommand evaluate;
  LedgerCommand ledger;
  QuickstartCommand quickstart;
  train.Add(app);
  actors.Add(app);
  sweep.Add(app);
  report.Add(app);
  status.Add(app);
  evaluate.Add(app);
  ledger.Add(app);
  quickstart.Add(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return ParseErrorCode(app, e);
  }
  try {
    if (*train.app) return train.Run(terminal);
    if (*actors.app) return actors.Run();
    if (*sweep.app) return sweep.Run();
    if (*report.app) return report.Run();
    if (*status.app) return status.Run();
    if (*evaluate.app) return evaluate.Run();
    if (*ledger.app) return ledger.Run();
    if (*quickstart.app) return quickstart.Run(terminal);
  } catch (const cher::Error& e) {
    std::cerr << "cher-coordinator: " << e.what() << "\n";
    return cher::kExitFailure;
  }
  return cher::kExitUsage;
}
