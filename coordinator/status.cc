#include "coordinator/status.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <ostream>
#include <utility>
#include <vector>

#include "common/util/check.h"
#include "common/util/csv.h"
#include "coordinator/display.h"
#include "coordinator/run_files.h"

namespace cher::coordinator {

namespace {

namespace fs = std::filesystem;

// One (actor, incarnation) as transport.csv's rows of every learner segment tell it.
struct HeardActor {
  int64_t actor = 0;
  std::string incarnation;
  std::string host;  // the newest segment's that names one
  double chunks = 0.0, lost = 0.0;
  std::optional<double> last_heard_s;  // the newest, on the learner's clock
};

// One line per actor incarnation the run's learner hears or heard (transport.csv), after a line
// naming the learner's host: host (marked remote when it is not the learner's), id,
// incarnation, chunks, lost and when it was last heard. "Last seen" is reckoned on the learner's
// clock (the newest unattributed row's last_heard_s is the time its learner wrote the file)
// plus the file's age, so no actor host's clock enters it. Prints nothing for a run without
// transport.csv or an actor column; a file too old for host and last_heard_s shows "-".
void PrintActors(const std::string& run_dir, const RunSnapshot& s, std::ostream& out) {
  const fs::path path = fs::path(run_dir) / "transport.csv";
  const CsvTable transport = CsvTable::Read(path.string());
  const std::optional<size_t> actor_at = transport.Find("actor");
  const std::optional<size_t> incarnation_at = transport.Find("incarnation");
  if (!actor_at || !incarnation_at) return;
  const std::optional<size_t> host_at = transport.Find("host");
  const std::vector<double> chunks = transport.Numbers("chunks");
  const std::vector<double> lost = transport.Numbers("lost");
  const std::vector<double> heard = transport.Numbers("last_heard_s");
  std::string learner_host;
  std::optional<double> written_at;
  std::map<std::pair<int64_t, std::string>, HeardActor> actors;
  for (size_t i = 0; i < transport.rows().size(); ++i) {
    const std::vector<std::string>& row = transport.rows()[i];
    const std::string host = host_at ? row[*host_at] : "";
    if (row[*actor_at] == "unattributed") {
      // the rows come in segment order: the last is the newest learner's
      learner_host = host;
      written_at = std::isfinite(heard[i]) ? std::optional<double>(heard[i]) : std::nullopt;
      continue;
    }
    const std::optional<double> id = ParseNumber(row[*actor_at]);
    if (!id || !std::isfinite(*id)) continue;
    HeardActor& actor = actors[{static_cast<int64_t>(*id), row[*incarnation_at]}];
    actor.actor = static_cast<int64_t>(*id);
    actor.incarnation = row[*incarnation_at];
    if (!host.empty()) actor.host = host;
    if (std::isfinite(chunks[i])) actor.chunks += chunks[i];
    if (std::isfinite(lost[i])) actor.lost += lost[i];
    if (std::isfinite(heard[i]) && (!actor.last_heard_s || heard[i] > *actor.last_heard_s)) {
      actor.last_heard_s = heard[i];
    }
  }
  if (learner_host.empty()) learner_host = s.host;  // a file from before the host column
  std::optional<double> file_age_s;
  std::error_code ec;
  const auto written = fs::last_write_time(path, ec);
  if (!ec) {
    file_age_s = std::max(
        0.0, std::chrono::duration<double>(fs::file_time_type::clock::now() - written).count());
  }
  out << "actors heard by the learner" << (learner_host.empty() ? "" : " on " + learner_host)
      << " (transport.csv"
      << (file_age_s ? ", written " + FormatDuration(*file_age_s) + " ago" : std::string())
      << "):" << (actors.empty() ? " none yet" : "") << "\n";
  if (actors.empty()) return;
  char line[512];
  std::snprintf(line, sizeof line, "  %-28s %6s %20s %10s %8s  %s\n", "host", "actor",
                "incarnation", "chunks", "lost", "last seen");
  out << line;
  for (const auto& [key, a] : actors) {
    std::string host = a.host.empty() ? "-" : a.host;
    if (!a.host.empty() && !learner_host.empty() && a.host != learner_host) host += " (remote)";
    std::string seen = "-";
    if (a.last_heard_s && written_at && file_age_s) {
      seen = FormatDuration(std::max(0.0, *written_at - *a.last_heard_s) + *file_age_s) + " ago";
    }
    std::snprintf(line, sizeof line, "  %-28s %6lld %20s %10s %8s  %s\n", host.c_str(),
                  static_cast<long long>(a.actor), a.incarnation.c_str(),
                  Decimal(a.chunks, 0).c_str(), Decimal(a.lost, 0).c_str(), seen.c_str());
    out << line;
  }
}

}  // namespace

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
    // what the report would leave out, said while the run goes on
    if (!s.diverged.empty()) {
      processes += std::string(processes.empty() ? "" : " ") + "(diverged: " + s.diverged + ")";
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
  // a run directory's own listing goes on with the actors its learner hears
  if (IsRunDir(dir)) PrintActors(runs.front(), *snapshots.front(), out);
  // every run is listed; those that could not be read make the listing a failure
  CHER_THROW_UNLESS(unreadable == 0, unreadable, " of ", runs.size(), " runs in ", dir,
                    " could not be read (listed above as unreadable)");
  return static_cast<int>(runs.size());
}

}  // namespace cher::coordinator
