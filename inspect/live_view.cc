#include "inspect/live_view.h"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <sstream>

#include "common/config/run_config.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/transport/wire_types.h"
#include "common/util/process.h"

namespace cher::inspect {
namespace t = cher::transport;

namespace {

std::string Fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string General(double value) {
  char text[64];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

std::optional<double> Named(const Metrics& m, const std::string& name) {
  for (size_t i = 0; i < m.names.size() && i < m.values.size(); ++i) {
    if (m.names[i] == name) return m.values[i];
  }
  return std::nullopt;
}

}  // namespace

LiveView::LiveView(std::string run_id) : run_id_(std::move(run_id)) {}

LiveView::Process& LiveView::ProcessOf(const std::string& role, int32_t actor_id,
                                       int64_t incarnation, int64_t utime) {
  const std::string key =
      role == "eval" ? "eval" : std::string("actor ") + std::to_string(actor_id);
  Process& p = processes_[key];
  if (p.first_heard_utime == 0 || p.incarnation != incarnation) {
    // a new process start: its own counters
    p = Process{};
    p.role = role;
    p.actor_id = actor_id;
    p.incarnation = incarnation;
    p.first_heard_utime = utime;
  }
  return p;
}

void LiveView::OnHeartbeat(const Heartbeat& hb, int64_t utime) {
  if (hb.role == "learner") {
    learner_state_ = hb.state;
    if (learner_version_ == 0) learner_version_ = hb.weights_version;
    return;
  }
  if (hb.role != "actor" && hb.role != "eval") return;
  Process& p = ProcessOf(hb.role, hb.actor_id, hb.incarnation, utime);
  p.state = hb.state;
  p.steps = hb.steps;
  p.weights_version = hb.weights_version;
}

void LiveView::Handle(const std::string& channel, std::span<const uint8_t> bytes) {
  const transport::WireType* type = transport::TypeByChannel(channel);
  if (type == nullptr) return;
  if (const auto parts = transport::SplitChannel(channel)) {
    if (runs_heard_.find(parts->first) == std::string::npos) {
      if (!runs_heard_.empty()) runs_heard_ += ' ';
      runs_heard_ += parts->first;
    }
  }
  t::Expectations expect;
  expect.run_id = run_id_;
  const int64_t now = NowUtime();
  const std::string stream = type->stream;
  auto decode = [&](auto tag) {
    using Plain = decltype(tag);
    auto decoded = t::Decode<Plain>(bytes, expect);
    if (!decoded.ok()) rejected_.Add(decoded.error());
    return decoded;
  };
  if (stream == "HEARTBEAT") {
    if (auto d = decode(Heartbeat{})) OnHeartbeat(d.value(), now);
  } else if (stream == "TRANSITIONS") {
    if (auto d = decode(TransitionChunk{})) {
      const TransitionChunk& c = d.value();
      Process& p = ProcessOf("actor", c.actor_id, c.actor_incarnation, now);
      ++p.chunks;
      p.chunk_steps += c.num_steps;
      p.last_chunk_version = c.weights_version;
    }
  } else if (stream == "EPISODES") {
    if (auto d = decode(EpisodeSummary{})) {
      const EpisodeSummary& e = d.value();
      if (e.is_eval) {
        if (e.weights_version != eval_version_) {
          eval_version_ = e.weights_version;
          eval_episodes_ = eval_successes_ = 0;
        }
        ++eval_episodes_;
        eval_successes_ += e.success ? 1 : 0;
        eval_last_success_ = e.success;
      } else {
        ProcessOf("actor", e.actor_id, e.actor_incarnation, now).last_return = e.episode_return;
      }
    }
  } else if (stream == "METRICS") {
    if (auto d = decode(Metrics{})) {
      metrics_ = std::move(d).value();
    }
  } else if (stream == "WEIGHTS") {
    // the newest version the learner sent (re-sends repeat it; a new learner starts again at 1)
    if (auto d = decode(WeightsFragment{})) learner_version_ = d.value().version;
  } else if (stream == "CONFIG") {
    if (auto d = decode(ConfigMessage{})) {
      try {
        buffer_transitions_ =
            config::ParseRunConfig(d.value().config_toml, "CONFIG").algo.buffer_transitions;
      } catch (const std::exception&) {
        buffer_transitions_ = 0;  // another version's config: fill shown without capacity
      }
    }
  }
}

std::string LiveView::Render(int64_t now_utime, bool terminal) {
  const double dt_s =
      last_render_utime_ > 0 ? static_cast<double>(now_utime - last_render_utime_) * 1e-6 : 0.0;
  last_render_utime_ = now_utime;
  for (auto& [key, p] : processes_) {
    p.chunks_per_s = dt_s > 0 ? static_cast<double>(p.chunks - p.chunks_at_render) / dt_s : 0.0;
    p.steps_per_s =
        dt_s > 0 ? static_cast<double>(p.chunk_steps - p.chunk_steps_at_render) / dt_s : 0.0;
    p.chunks_at_render = p.chunks;
    p.chunk_steps_at_render = p.chunk_steps;
  }
  auto staleness = [&](const Process& p) -> std::string {
    const int64_t acted = p.role == "eval" ? p.weights_version
                                           : (p.chunks ? p.last_chunk_version : p.weights_version);
    if (acted < 0 || learner_version_ <= 0) return "-";
    return std::to_string(learner_version_ - acted);
  };
  std::string replay = "-";
  if (metrics_) {
    replay = std::to_string(metrics_->replay_size);
    if (buffer_transitions_ > 0) {
      replay += std::string("/") + std::to_string(buffer_transitions_) + " (" +
                Fixed(100.0 * static_cast<double>(metrics_->replay_size) /
                          static_cast<double>(buffer_transitions_),
                      1) +
                "%)";
    }
  }
  std::string eval = "none yet";
  if (eval_last_success_) {
    eval = std::string("last episode ") + (*eval_last_success_ ? "success" : "failure") +
           ", version " + std::to_string(eval_version_) + ": " + std::to_string(eval_successes_) +
           std::string("/") + std::to_string(eval_episodes_);
  }
  std::ostringstream out;
  if (!terminal) {
    const std::string stamp =
        std::string("live t=") + Fixed(static_cast<double>(now_utime) * 1e-6, 3) + " ";
    out << stamp << "learner state=" << learner_state_;
    if (metrics_) {
      const Metrics& m = *metrics_;
      out << " steps=" << m.steps << " updates=" << m.updates_worker
          << " updates_per_s=" << Fixed(m.updates_per_s, 1) << " replay=" << replay
          << " lambda=" << General(m.lambda) << " q_worker=" << General(m.q_worker);
      for (const char* name : {"critic_loss_worker", "critic_loss_manager", "actor_loss_worker",
                               "actor_loss_manager"}) {
        if (const auto v = Named(m, name)) out << ' ' << name << '=' << General(*v);
      }
    }
    out << " rejected=" << rejected() << "\n";
    for (const auto& [key, p] : processes_) {
      out << stamp
          << (p.role == "eval" ? "eval" : std::string("actor=") + std::to_string(p.actor_id))
          << " incarnation=" << p.incarnation << " state=" << p.state
          << " chunks_per_s=" << Fixed(p.chunks_per_s, 1)
          << " steps_per_s=" << Fixed(p.steps_per_s, 1) << " staleness=" << staleness(p)
          << " last_return=" << (p.last_return ? General(*p.last_return) : "-") << "\n";
    }
    out << stamp << "evaluation " << eval << "\n";
    return out.str();
  }
  // a terminal: the whole view redrawn from the top-left corner
  char line[256];
  out << "\x1b[H\x1b[2J";
  out << "cher-inspect live   runs: " << (runs_heard_.empty() ? "(none heard)" : runs_heard_)
      << "   rejected messages: " << rejected() << "\n\n";
  out << "LEARNER  " << learner_state_;
  if (metrics_) {
    const Metrics& m = *metrics_;
    out << "   steps " << m.steps << "   updates " << m.updates_worker << " ("
        << Fixed(m.updates_per_s, 1) << "/s)   weights v" << m.weights_version << "\n";
    out << "  replay " << replay << "   lambda " << General(m.lambda) << "   q_worker "
        << General(m.q_worker) << "\n";
    // short labels, so the view fits 80 columns
    out << "  losses";
    const std::pair<const char*, const char*> losses[] = {{"critic_loss_worker", "critic w"},
                                                          {"critic_loss_manager", "critic m"},
                                                          {"actor_loss_worker", "actor w"},
                                                          {"actor_loss_manager", "actor m"},
                                                          {"lambda_loss", "lambda"}};
    for (const auto& [name, label] : losses) {
      if (const auto v = Named(m, name)) out << "  " << label << " " << General(*v);
    }
  }
  out << "\n\n";
  std::snprintf(line, sizeof line, "%-8s %-10s %9s %9s %9s %12s %10s\n", "PROCESS", "STATE",
                "chunks/s", "steps/s", "staleness", "last return", "steps");
  out << line;
  for (const auto& [key, p] : processes_) {
    std::snprintf(line, sizeof line, "%-8s %-10s %9.1f %9.1f %9s %12s %10lld\n", key.c_str(),
                  p.state.c_str(), p.chunks_per_s, p.steps_per_s, staleness(p).c_str(),
                  p.last_return ? General(*p.last_return).c_str() : "-",
                  static_cast<long long>(p.steps));
    out << line;
  }
  out << "\nEVAL     " << eval << "\n";
  return out.str();
}

int RunLive(const LiveOptions& options) {
  t::LcmTransport transport(options.url);
  LiveView view(options.run_id);
  const std::string pattern =
      options.run_id.empty() ? "CHER/.*" : t::RunChannelPattern(options.run_id);
  t::SubscribeOptions subscribe;
  subscribe.queue_capacity = 0;  // drained continuously below: never LCM's silent 30
  transport.Subscribe(
      pattern,
      [&view](const std::string& channel, std::span<const uint8_t> bytes) {
        view.Handle(channel, bytes);
      },
      subscribe);
  const ScopedStopSignals signals;
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  view.Render(NowUtime(), options.terminal);  // starts the rate clock
  for (;;) {
    try {
      transport.HandleTimeout(20);
    } catch (const std::exception&) {
      if (!ScopedStopSignals::requested())
        throw;  // a stop signal interrupts LCM's wait, which it reports as a failure
    }
    const auto now = std::chrono::steady_clock::now();
    if (now >= next + std::chrono::duration<double>(options.period_s)) {
      next = now;
      std::fputs(view.Render(NowUtime(), options.terminal).c_str(), stdout);
      std::fflush(stdout);
    }
    if (ScopedStopSignals::requested()) break;
    if (options.duration_s > 0 &&
        now - start >= std::chrono::duration<double>(options.duration_s)) {
      break;
    }
  }
  return 0;
}

}  // namespace cher::inspect
