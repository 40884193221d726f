// cher-inspect: live view of a run's LCM traffic, LCM log summaries and exports, parameter hashes.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/config/run_config.h"
#include "common/util/process.h"
#include "inspect/action_stats.h"
#include "inspect/csv_export.h"
#include "inspect/live_view.h"
#include "inspect/log_summary.h"
#include "inspect/params.h"

namespace {

namespace fs = std::filesystem;

int Fail(int code, const std::string& message) {
  std::fprintf(stderr, "cher-inspect: %s\n", message.c_str());
  return code;
}

// Where a log was not read to its end, says so. @returns the exit code: 1 for damage inside it
// (a seal that does not match, a header that cannot be an event's), 0 for a torn tail, how a
// live journal ends, whose sealed prefix is what was written.
int StoppedEarly(const std::string& path, const std::optional<cher::transport::LogDamage>& damage,
                 const std::string& what) {
  if (!damage) return 0;
  std::fprintf(stderr, "cher-inspect: %s: %s\n", path.c_str(),
               cher::inspect::DescribeLogStop(*damage, what).c_str());
  return damage->torn_tail() ? 0 : 1;
}

// Runs cher-actor, which sits beside this binary, in place of this process.
int RunActor(const std::vector<std::string>& args) {
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  if (error) return Fail(1, "cannot find this binary's folder: " + error.message());
  const std::string actor = (self.parent_path() / "cher-actor").string();
  std::vector<char*> argv = {const_cast<char*>(actor.c_str())};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(actor.c_str(), argv.data());
  return Fail(1, "cannot run " + actor + ": " + std::strerror(errno));
}

// One subcommand each: its options, added to the app, and what it does once parsed.
struct LiveCommand {
  std::string url, run;
  double seconds = 0.0;
  bool plain = false;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("live", "a once-a-second view of a running run");
    app->add_option("--url", url, "LCM URL to listen on (every run on it)");
    app->add_option("--run", run, "a run directory: its config.toml gives URL and run id");
    app->add_option("--seconds", seconds, "stop after this many seconds (0: until Ctrl-C)");
    app->add_flag("--plain", plain, "plain lines even in a terminal");
  }
  int Run() const {
    if (url.empty() == run.empty()) return Fail(2, "live needs one of --url or --run");
    cher::inspect::LiveOptions options;
    options.url = url;
    if (!run.empty()) {
      const auto config = cher::config::LoadRunConfig(run + "/config.toml");
      options.url = config.run.lcm_url;
      options.run_id = config.run.run_id;
    }
    options.duration_s = seconds;
    options.terminal = !plain && ::isatty(STDOUT_FILENO);
    return cher::inspect::RunLive(options);
  }
};

struct LogCommand {
  std::string path, export_channel;
  bool json = false, csv = false, expand = false;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("log", "summarize an LCM log or journal, or export a channel");
    app->add_option("FILE", path, "an LCM eventlog (lcm-logger's log.lcm or journal.lcm)")
        ->required();
    app->add_flag("--json", json, "the summary as JSON");
    app->add_option("--export", export_channel, "a channel to export");
    app->add_flag("--csv", csv, "with --export: CSV on standard output");
    app->add_flag("--expand", expand, "with --export: one column per array element");
  }
  int Run() const {
    if (!export_channel.empty()) {
      if (!csv) return Fail(2, "--export needs --csv (the only export format)");
      const auto counts = cher::inspect::ExportChannelCsv(path, export_channel, expand, std::cout);
      std::cout.flush();
      std::fprintf(stderr, "cher-inspect: %lld rows from %s (%lld unreadable messages skipped)\n",
                   static_cast<long long>(counts.rows), export_channel.c_str(),
                   static_cast<long long>(counts.skipped));
      return StoppedEarly(path, counts.damage, "the export");
    }
    if (csv || expand) return Fail(2, "--csv and --expand go with --export CHANNEL");
    const auto summary = cher::inspect::SummarizeLog(path);
    if (json) {
      std::cout << cher::inspect::ToJson(summary).dump(2) << "\n";
    } else {
      std::cout << cher::inspect::ToText(summary);
    }
    // a damaged log is a failure for scripts, after everything readable is shown
    if (summary.damage) {
      std::fprintf(stderr, "cher-inspect: %s is damaged at byte %lld: %s\n", path.c_str(),
                   static_cast<long long>(summary.damage->offset), summary.damage->reason.c_str());
      return cher::kExitFailure;
    }
    return 0;
  }
};

struct ActionsCommand {
  std::string journal;
  int64_t window = 200;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand(
        "actions",
        "the worker's actions and the manager's goals, first and last chunks of a journal");
    app->add_option("JOURNAL", journal, "a learner's journal.lcm")->required();
    app->add_option("--chunks", window, "chunks in each window (default 200)")
        ->check(CLI::PositiveNumber);
  }
  int Run() const {
    const auto stats = cher::inspect::SummarizeActions(journal, window);
    std::cout << cher::inspect::FormatActionStats(stats) << std::flush;
    return StoppedEarly(journal, stats.damage, "the summary");
  }
};

struct ParamsCommand {
  std::string checkpoint, config_path;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand("params", "hash a checkpoint's network parameters");
    app->add_option("CKPT", checkpoint, "a learner checkpoint (checkpoints/latest.ckpt)")
        ->required();
    app->add_option("--config", config_path,
                    "its resolved config.toml (default: the run directory's, two folders up)");
  }
  int Run() const {
    const std::string path =
        config_path.empty()
            ? (fs::path(checkpoint).parent_path().parent_path() / "config.toml").string()
            : config_path;
    cher::config::RunConfig config;
    try {
      config = cher::config::LoadRunConfig(path);
      cher::config::TaskOf(config);
    } catch (const std::exception& e) {
      return Fail(2, e.what());
    }
    std::cout << cher::rl::ToText(cher::inspect::HashCheckpoint(checkpoint, config));
    return 0;
  }
};

struct VideoCommand {
  std::string run, out, checkpoint, target;
  int width = 480, height = 360, max_steps = 0;
  CLI::App* app = nullptr;

  void Add(CLI::App& parent) {
    app = parent.add_subcommand(
        "video",
        "render one deterministic evaluation episode of a run's checkpointed policy (MuJoCo "
        "tasks; runs cher-actor --video, which links the simulator and the renderer)");
    app->add_option("RUN", run, "a run directory")->required();
    app->add_option("--out", out, "FILE.mp4, FILE.gif, or FILE.png (the last frame)")->required();
    app->add_option("--checkpoint", checkpoint, "a checkpoint file instead of the newest good one");
    app->add_option("--target", target,
                    "X,Y: one of the task's evaluation targets (default: its first)");
    app->add_option("--width", width, "pixels (default 480)")->check(CLI::Range(16, 640));
    app->add_option("--height", height, "pixels (default 360)")->check(CLI::Range(16, 480));
    app->add_option("--max-steps", max_steps, "show at most N steps (0: all)")
        ->check(CLI::NonNegativeNumber);
  }
  int Run() const {
    std::vector<std::string> args = {"--video",     run,
                                     "--out",       out,
                                     "--width",     std::to_string(width),
                                     "--height",    std::to_string(height),
                                     "--max-steps", std::to_string(max_steps)};
    if (!checkpoint.empty()) args.insert(args.end(), {"--checkpoint", checkpoint});
    if (!target.empty()) args.insert(args.end(), {"--target", target});
    return RunActor(args);
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "cher-inspect: watch a run live, read LCM logs and journals, hash parameters, render "
      "videos"};
  app.require_subcommand(1);
  LiveCommand live;
  LogCommand log;
  ActionsCommand actions;
  ParamsCommand params;
  VideoCommand video;
  live.Add(app);
  log.Add(app);
  actions.Add(app);
  params.Add(app);
  video.Add(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), cher::kExitUsage);
  }
  if (*video.app) return video.Run();
  try {
    if (*live.app) return live.Run();
    if (*actions.app) return actions.Run();
    if (*log.app) return log.Run();
    return params.Run();
  } catch (const std::exception& e) {
    return Fail(1, e.what());
  }
}
