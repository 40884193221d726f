#include "coordinator/status.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>

#include "common/util/check.h"
#include "coordinator/display.h"
#include "coordinator/run_files.h"

namespace cher::coordinator {

int PrintStatus(const std::string& dir, std::ostream& out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status what = fs::status(dir, ec);
  const bool missing = !ec || ec == std::errc::no_such_file_or_directory;
  CHER_THROW_UNLESS(fs::exists(what), dir,
                    missing ? std::string(" does not exist") : " cannot be read: " + ec.message());
  CHER_THROW_UNLESS(fs::is_directory(what), dir, " is not a directory");
  const std::vector<std::string> runs = FindRunDirs(dir);
  if (runs.empty()) {
    out << "no runs in " << dir << "\n";
    return 0;
  }
  // every run read first: a run directory that cannot be read is the error itself
  std::vector<std::optional<RunSnapshot>> snapshots;
  std::vector<std::string> reasons;
  for (const std::string& run_dir : runs) {
    try {
      snapshots.push_back(ReadRunSnapshot(run_dir));
      reasons.emplace_back();
    } catch (const std::exception& e) {
      snapshots.push_back(std::nullopt);
      reasons.push_back(e.what());
    }
  }
  CHER_THROW_UNLESS(!IsRunDir(dir) || snapshots.front().has_value(), "cannot read the run ", dir,
                    ": ", reasons.front());
  char line[512];
  std::snprintf(line, sizeof line, "%-36s %-9s %-22s %12s %8s %9s %6s %8s  %s\n", "run", "state",
                "where", "steps", "steps/s", "return", "eval", "ETA", "processes");
  out << line;
  int unreadable = 0;
  for (size_t i = 0; i < runs.size(); ++i) {
    if (!snapshots[i]) {
      out << runs[i] << ": unreadable: " << reasons[i] << "\n";
      ++unreadable;
      continue;
    }
    const RunSnapshot& s = *snapshots[i];
    // a learner whose progress rows stopped coming while its run goes on is silent: no ETA
    const bool silent = s.coordinator_alive && !s.finished && s.progress_age_s &&
                        *s.progress_age_s > s.silent_after_s;
    std::string state = s.finished             ? "finished"
                        : !s.coordinator_alive ? "stopped"
                        : silent               ? "silent"
                                               : "running";
    std::string where = s.host.empty() ? "-" : s.host + ":" + std::to_string(s.port);
    std::string processes;
    int alive = 0;
    for (const ProcessEntry& p : s.processes) {
      if (!p.alive) continue;
      ++alive;
      processes += (processes.empty() ? "" : " ") + p.name + "=" + std::to_string(p.pid);
    }
    if (s.coordinator_alive) {
      processes = "coordinator=" + std::to_string(s.coordinator_pid) +
                  (processes.empty() ? "" : " " + processes);
    } else if (!s.finished && !s.stop_reason.empty()) {
      processes = "(" + s.stop_reason + ")";
    }
    if (silent) {
      processes +=
          " (the learner has written no progress for " + FormatDuration(*s.progress_age_s) + ")";
    }
    const std::string steps = Decimal(s.steps, 0) + "/" + std::to_string(s.target_steps);
    const std::optional<double> eta = s.coordinator_alive && !silent ? s.eta_s() : std::nullopt;
    std::snprintf(line, sizeof line, "%-36s %-9s %-22s %12s %8s %9s %6s %8s  %s\n",
                  s.run_id.c_str(), state.c_str(), where.c_str(), steps.c_str(),
                  Decimal(s.steps_per_s, 0).c_str(), Decimal(s.return_mean100, 2).c_str(),
                  Decimal(s.eval_success, 2).c_str(), eta ? FormatDuration(*eta).c_str() : "-",
                  processes.c_str());
    out << line;
  }
  // every run is listed; those that could not be read make the listing a failure
  CHER_THROW_UNLESS(unreadable == 0, unreadable, " of ", runs.size(), " runs in ", dir,
                    " could not be read (listed above as unreadable)");
  return static_cast<int>(runs.size());
}

}  // namespace cher::coordinator
