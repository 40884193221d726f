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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "cher-inspect: watch a run live, read LCM logs and journals, hash parameters, render "
      "videos"};
  app.require_subcommand(1);

  std::string live_url, live_run;
  double live_seconds = 0.0;
  bool live_plain = false;
  CLI::App* live = app.add_subcommand("live", "a once-a-second view of a running run");
  live->add_option("--url", live_url, "LCM URL to listen on (every run on it)");
  live->add_option("--run", live_run, "a run directory: its config.toml gives URL and run id");
  live->add_option("--seconds", live_seconds, "stop after this many seconds (0: until Ctrl-C)");
  live->add_flag("--plain", live_plain, "plain lines even in a terminal");

  std::string log_path, export_channel;
  bool log_json = false, log_csv = false, log_expand = false;
  CLI::App* log = app.add_subcommand("log", "summarize an LCM log or journal, or export a channel");
  log->add_option("FILE", log_path, "an LCM eventlog (lcm-logger's log.lcm or journal.lcm)")
      ->required();
  log->add_flag("--json", log_json, "the summary as JSON");
  log->add_option("--export", export_channel, "a channel to export");
  log->add_flag("--csv", log_csv, "with --export: CSV on standard output");
  log->add_flag("--expand", log_expand, "with --export: one column per array element");

  std::string actions_journal;
  int64_t actions_window = 200;
  CLI::App* actions = app.add_subcommand(
      "actions",
      "the worker's actions and the manager's goals, first and last chunks of a journal");
  actions->add_option("JOURNAL", actions_journal, "a learner's journal.lcm")->required();
  actions->add_option("--chunks", actions_window, "chunks in each window (default 200)")
      ->check(CLI::PositiveNumber);

  std::string ckpt_path, ckpt_config;
  CLI::App* params = app.add_subcommand("params", "hash a checkpoint's network parameters");
  params->add_option("CKPT", ckpt_path, "a learner checkpoint (checkpoints/latest.ckpt)")
      ->required();
  params->add_option("--config", ckpt_config,
                     "its resolved config.toml (default: the run directory's, two folders up)");

  std::string video_run, video_out, video_checkpoint, video_target;
  int video_width = 480, video_height = 360, video_max_steps = 0;
  CLI::App* video = app.add_subcommand(
      "video",
      "render one deterministic evaluation episode of a run's checkpointed policy (MuJoCo tasks; "
      "runs cher-actor --video, which links the simulator and the renderer)");
  video->add_option("RUN", video_run, "a run directory")->required();
  video->add_option("--out", video_out, "FILE.mp4, FILE.gif, or FILE.png (the last frame)")
      ->required();
  video->add_option("--checkpoint", video_checkpoint,
                    "a checkpoint file instead of the newest good one");
  video->add_option("--target", video_target,
                    "X,Y: one of the task's evaluation targets (default: its first)");
  video->add_option("--width", video_width, "pixels (default 480)")->check(CLI::Range(16, 640));
  video->add_option("--height", video_height, "pixels (default 360)")->check(CLI::Range(16, 480));
  video->add_option("--max-steps", video_max_steps, "show at most N steps (0: all)")
      ->check(CLI::NonNegativeNumber);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), 2);
  }

  if (*video) {
    std::vector<std::string> args = {"--video",     video_run,
                                     "--out",       video_out,
                                     "--width",     std::to_string(video_width),
                                     "--height",    std::to_string(video_height),
                                     "--max-steps", std::to_string(video_max_steps)};
    if (!video_checkpoint.empty()) args.insert(args.end(), {"--checkpoint", video_checkpoint});
    if (!video_target.empty()) args.insert(args.end(), {"--target", video_target});
    return RunActor(args);
  }
  try {
    if (*live) {
      if (live_url.empty() == live_run.empty()) return Fail(2, "live needs one of --url or --run");
      cher::inspect::LiveOptions options;
      options.url = live_url;
      if (!live_run.empty()) {
        const auto config = cher::config::LoadRunConfig(live_run + "/config.toml");
        options.url = config.run.lcm_url;
        options.run_id = config.run.run_id;
      }
      options.duration_s = live_seconds;
      options.terminal = !live_plain && ::isatty(STDOUT_FILENO);
      return cher::inspect::RunLive(options);
    }
    if (*actions) {
      std::cout << cher::inspect::FormatActionStats(
          cher::inspect::SummarizeActions(actions_journal, actions_window));
      return 0;
    }
    if (*log) {
      if (!export_channel.empty()) {
        if (!log_csv) return Fail(2, "--export needs --csv (the only export format)");
        const auto counts =
            cher::inspect::ExportChannelCsv(log_path, export_channel, log_expand, std::cout);
        std::fprintf(stderr, "cher-inspect: %lld rows from %s (%lld unreadable messages skipped)\n",
                     static_cast<long long>(counts.rows), export_channel.c_str(),
                     static_cast<long long>(counts.skipped));
        return 0;
      }
      if (log_csv || log_expand) return Fail(2, "--csv and --expand go with --export CHANNEL");
      const auto summary = cher::inspect::SummarizeLog(log_path);
      if (log_json) {
        std::cout << cher::inspect::ToJson(summary).dump(2) << "\n";
      } else {
        std::cout << cher::inspect::ToText(summary);
      }
      // a damaged log is a failure for scripts, after everything readable is shown
      if (summary.damage) {
        std::fprintf(stderr, "cher-inspect: %s is damaged at byte %lld: %s\n", log_path.c_str(),
                     static_cast<long long>(summary.damage->offset),
                     summary.damage->reason.c_str());
        return 1;
      }
      return 0;
    }
    // params
    if (ckpt_config.empty()) {
      ckpt_config = (fs::path(ckpt_path).parent_path().parent_path() / "config.toml").string();
    }
    cher::config::RunConfig config;
    try {
      config = cher::config::LoadRunConfig(ckpt_config);
      cher::config::TaskOf(config);
    } catch (const std::exception& e) {
      return Fail(2, e.what());
    }
    std::cout << cher::rl::ToText(cher::inspect::HashCheckpoint(ckpt_path, config));
    return 0;
  } catch (const std::exception& e) {
    return Fail(1, e.what());
  }
}
