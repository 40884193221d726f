#include "coordinator/actor_host.h"

#include <unistd.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <optional>
#include <ostream>
#include <set>

#include <nlohmann/json.hpp>

#include "common/config/run_config.h"
#include "common/transport/lcm_transport.h"
#include "common/util/check.h"
#include "common/util/process.h"
#include "common/util/supervisor.h"
#include "coordinator/port_lock.h"
#include "coordinator/run_listener.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

int ParseId(const std::string& text, const std::string& whole) {
  CHER_THROW_UNLESS(!text.empty() && text.size() <= 2 &&
                        text.find_first_not_of("0123456789") == std::string::npos,
                    "--ids '", whole, "': '", text,
                    "' is not an actor id (a whole number in [0, 63])");
  const int id = std::stoi(text);
  CHER_THROW_UNLESS(id <= 63, "--ids '", whole, "': ", id, " is over 63, the largest actor id");
  return id;
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", s);
  return text;
}

// the host pids.json beside the config names (a run directory's), if any
std::optional<std::string> PidsJsonHost(const std::string& config_path) {
  std::ifstream in(fs::path(config_path).parent_path() / "pids.json");
  if (!in) return std::nullopt;
  try {
    const nlohmann::json pids = nlohmann::json::parse(in);
    const std::string host = pids.value("host", "");
    if (!host.empty()) return host;
  } catch (const nlohmann::json::exception&) {
  }
  return std::nullopt;
}

std::string TtlRefusal(const std::string& url, const std::string& learner_host,
                       const std::string& told_by) {
  return "the run's LCM URL " + url +
         " has ttl=0, which keeps its traffic on the learner's host '" + learner_host + "' (" +
         told_by + "); this host is '" + HostName() +
         "': actors on another host need a run started with ttl=1 (docs/CLUSTER.md)";
}

// Why the run cannot take actors `ids` from this host, from what `listener` heard; nullopt when
// it can.
std::optional<std::string> Refusal(const config::RunConfig& config, const std::string& config_path,
                                   const std::vector<int>& ids, const RunListener& listener,
                                   double listen_s) {
  const std::string& url = config.run.lcm_url;
  const std::string& run_id = config.run.run_id;
  const bool host_local = transport::UrlTtl(url) == 0;
  if (!listener.learner()) {
    const std::optional<std::string> host = PidsJsonHost(config_path);
    if (host_local && host && *host != HostName()) {
      return TtlRefusal(url, *host, "the run directory's pids.json names it");
    }
    return "no learner of run " + run_id + " heard on " + url + " in " + Seconds(listen_s) +
           ": the run is not live (not started, finished or stopped)" +
           (host_local ? "; its URL has ttl=0, which reaches only the learner's own host"
                       : "; or multicast does not reach this host (docs/CLUSTER.md's checklist)");
  }
  const Heartbeat& learner = listener.learner()->heartbeat;
  if (host_local && learner.hostname != HostName()) {
    return TtlRefusal(url, learner.hostname, "its learner's heartbeat names it");
  }
  const int64_t hash = config::ConfigHash(config);
  if (learner.config_hash != hash) {
    return "the learner of run " + run_id + " runs another config (hash " +
           std::to_string(learner.config_hash) + ", " + config_path + "'s " + std::to_string(hash) +
           "): copy the run's config.toml from the learner's host again";
  }
  if (listener.learner_stopped()) {
    return "the learner of run " + run_id + " is stopping the run" +
           (listener.stop_reason().empty() ? "" : " (" + listener.stop_reason() + ")");
  }
  // an actor that said "stopping" is on its way out; one heard within the window holds its id
  std::string taken;
  for (const int id : ids) {
    const auto heard = listener.actors().find(id);
    if (heard == listener.actors().end() || heard->second.heartbeat.state == "stopping") continue;
    const Heartbeat& hb = heard->second.heartbeat;
    taken += std::string(taken.empty() ? "" : ", ") + std::to_string(id) + " (on " + hb.hostname +
             ", pid " + std::to_string(hb.pid) + ")";
  }
  if (!taken.empty()) {
    return "actor ids already running in run " + run_id + ": " + taken +
           "; the learner counts chunks per actor id, so choose ids no host uses";
  }
  return std::nullopt;
}

// One line on stderr: how many run, and what each actor and the learner last said.
std::string StatusLine(const Supervisor& supervisor, const std::vector<int>& ids,
                       const RunListener& listener) {
  int running = 0, restarts = 0;
  for (const ChildStatus& s : supervisor.statuses()) {
    running += s.state == ChildState::kRunning;
    restarts += s.restarts;
  }
  std::string line = "actors " + std::to_string(running) + " of " + std::to_string(ids.size()) +
                     " running, " + std::to_string(restarts) + " restart" +
                     (restarts == 1 ? "" : "s");
  const double now = MonotonicSeconds();
  if (listener.learner()) {
    const HeardProcess& l = *listener.learner();
    line += "; learner " + l.heartbeat.state + " at step " + std::to_string(l.heartbeat.steps) +
            ", weights v" + std::to_string(l.heartbeat.weights_version) + " (heard " +
            Seconds(now - listener.learner_heard_at_s()) + " ago)";
  }
  for (const int id : ids) {
    const ChildStatus& s = supervisor.status(TrainingActorName(id));
    line += "; " + s.name + ": ";
    const auto heard = listener.actors().find(id);
    // what this incarnation said, not a predecessor's or another host's
    if (s.state == ChildState::kRunning && heard != listener.actors().end() &&
        heard->second.heartbeat.pid == s.pid && heard->second.heard_at_s >= s.started_at_s) {
      const Heartbeat& hb = heard->second.heartbeat;
      line += hb.state + ", " + std::to_string(hb.steps) + " steps, " +
              (hb.weights_version < 0 ? std::string("no weights yet")
                                      : "weights v" + std::to_string(hb.weights_version));
    } else {
      line += s.state == ChildState::kRunning ? "starting" : s.last_exit_text;
    }
  }
  return line;
}

// Supervises the started actors until the run ends for them. @returns the exit code.
int Supervise(Supervisor& supervisor, const std::vector<int>& ids, RunListener& listener,
              const config::RunConfig& config, const ActorHostOptions& options,
              const std::string& logs_dir, std::ostream& err) {
  auto say = [&err](const std::string& text) { err << "cher: " << text << "\n" << std::flush; };
  const ScopedStopSignals signals;
  const double started = MonotonicSeconds();
  double next_status = started + std::min(options.status_s, 2.0);
  std::optional<double> stop_heard_at;
  auto stop_all = [&](int code) {
    supervisor.StopAll(options.stop_grace_s);
    return code;
  };
  while (true) {
    listener.Poll(100);
    for (const ChildEvent& event : supervisor.Poll()) say(event.name + ": " + event.what);
    const double now = MonotonicSeconds();
    int running = 0, failed = 0;
    for (const ChildStatus& s : supervisor.statuses()) {
      running += s.state == ChildState::kRunning;
      failed += s.state == ChildState::kFailed;
    }
    if (ScopedStopSignals::requested()) {
      say("stop requested (signal " + std::to_string(ScopedStopSignals::signal_number()) +
          "); stopping the actors");
      return stop_all(kExitFailure);
    }
    if (running == 0) {
      if (failed > 0) {
        say(std::to_string(failed) + " of " + std::to_string(ids.size()) +
            " actors failed past their restarts; see " + logs_dir);
        return kExitFailure;
      }
      // an actor exits 0 only when the learner says stop or a signal tells it to
      say(listener.learner_stopped()
              ? "every actor ended: the learner stopped the run" +
                    (listener.stop_reason().empty() ? "" : " (" + listener.stop_reason() + ")")
              : std::string("every actor ended by itself (exit 0), though this host heard no "
                            "stop from the learner: a signal from elsewhere?"));
      return 0;
    }
    if (listener.learner_stopped()) {
      // an actor restarted after the stop waits for a learner that is gone: it is not failing
      if (!stop_heard_at) stop_heard_at = now;
      if (now - *stop_heard_at > options.actor_exit_s) {
        say(std::to_string(running) + " actors still running " + Seconds(options.actor_exit_s) +
            " after the learner's stop; stopping them");
        return stop_all(failed > 0 ? kExitFailure : 0);
      }
    } else {
      const double silent = now - std::max(started, listener.learner_heard_at_s());
      if (silent > config.actor.learner_timeout_s) {
        say("the learner of run " + config.run.run_id + " has been silent for " + Seconds(silent) +
            " (actor.learner_timeout_s): its actors give it up; stopping them");
        return stop_all(kExitFailure);
      }
    }
    if (now >= next_status) {
      say(StatusLine(supervisor, ids, listener));
      next_status = now + options.status_s;
    }
  }
}

}  // namespace

std::vector<int> ParseActorIds(const std::string& text) {
  std::vector<int> ids;
  const size_t dash = text.find('-');
  if (dash != std::string::npos) {
    const int first = ParseId(text.substr(0, dash), text);
    const int last = ParseId(text.substr(dash + 1), text);
    CHER_THROW_UNLESS(first <= last, "--ids '", text, "': the range ends before it begins");
    for (int id = first; id <= last; ++id) ids.push_back(id);
    return ids;
  }
  std::set<int> seen;
  size_t at = 0;
  while (true) {
    const size_t comma = text.find(',', at);
    const int id = ParseId(text.substr(at, comma - at), text);
    CHER_THROW_UNLESS(seen.insert(id).second, "--ids '", text, "' names actor ", id, " twice");
    ids.push_back(id);
    if (comma == std::string::npos) return ids;
    at = comma + 1;
  }
}

std::string DefaultActorLogsDir(const std::string& config_path) {
  return (fs::absolute(config_path).parent_path() / ("actors-" + HostName())).string();
}

int RunActorHost(const ActorHostOptions& options, std::ostream& err) {
  auto say = [&err](const std::string& text) { err << "cher: " << text << "\n" << std::flush; };
  // 1. the config, as its actors will read it
  config::RunConfig config;
  try {
    CHER_THROW_UNLESS(!options.ids.empty(), "no actor ids given");
    config = config::LoadRunConfig(options.config_path);
    config::TaskOf(config);
    transport::UrlTtl(config.run.lcm_url);
  } catch (const std::exception& e) {
    say(std::string("error: ") + e.what());
    return kExitUsage;
  }
  const std::string actor = ProgramPath(options.bin_dir, "cher-actor");
  if (::access(actor.c_str(), X_OK) != 0) {
    say("error: cannot execute '" + actor + "': build the cher-actor target");
    return kExitFailure;
  }
  try {
    // 2. the run's bus: is it live, are the ids free, is this host one that can hear it
    transport::LcmTransport transport(config.run.lcm_url);
    RunListener listener(&transport, config.run.run_id);
    say("listening " + Seconds(options.listen_s) + " for run " + config.run.run_id + " on " +
        config.run.lcm_url);
    listener.ListenFor(options.listen_s);
    if (const std::optional<std::string> refusal =
            Refusal(config, options.config_path, options.ids, listener, options.listen_s)) {
      say("error: " + *refusal + "; nothing started");
      return kExitUsage;
    }
    // 3. the actors, supervised as train supervises its own
    const std::string logs_dir =
        options.logs_dir.empty() ? DefaultActorLogsDir(options.config_path) : options.logs_dir;
    fs::create_directories(logs_dir);
    const Heartbeat& learner = listener.learner()->heartbeat;
    std::string names;
    for (const int id : options.ids) names += (names.empty() ? "" : ", ") + std::to_string(id);
    say("run " + config.run.run_id + " is live (learner on " + learner.hostname + ", step " +
        std::to_string(learner.steps) + "); starting actors " + names + " on " + HostName() +
        ", logs in " + logs_dir);
    Supervisor supervisor;
    // the actors read the config by a path that holds wherever they start
    const std::string config_path = fs::absolute(options.config_path).string();
    for (const int id : options.ids) {
      const std::string log = (fs::path(logs_dir) / (TrainingActorName(id) + ".log")).string();
      supervisor.Start(TrainingActorSpec(actor, config_path, id, log, options.max_restarts));
    }
    return Supervise(supervisor, options.ids, listener, config, options, logs_dir, err);
  } catch (const std::exception& e) {
    say(std::string("error: ") + e.what());
    return kExitFailure;
  }
}

}  // namespace cher::coordinator
