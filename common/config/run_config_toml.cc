// RunConfig out: the fully resolved TOML text (every default written out) and its hash.
#include <charconv>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "common/config/run_config.h"

namespace cher::config {
namespace {

std::string Number(double value) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string s(buffer, end);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // TOML floats need a dot
  return s;
}

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

template <typename T>
std::string List(const std::vector<T>& values) {
  std::string out = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) out += ", ";
    if constexpr (std::is_floating_point_v<T>) {
      out += Number(values[i]);
    } else if constexpr (std::is_same_v<T, std::string>) {
      out += Quoted(values[i]);
    } else {
      out += std::to_string(values[i]);
    }
  }
  return out + "]";
}

void WriteTd3(std::ostream& out, const char* name, const rl::Td3Config& c) {
  out << "\n[algo." << name << "]\n"
      << "hidden = " << List(c.hidden) << "\n"
      << "actor_lr = " << Number(c.actor_lr) << "\n"
      << "critic_lr = " << Number(c.critic_lr) << "\n"
      << "gamma = " << Number(c.gamma) << "\n"
      << "tau = " << Number(c.tau) << "\n"
      << "target_noise = " << Number(c.target_noise) << "\n"
      << "target_noise_clip = " << Number(c.target_noise_clip) << "\n"
      << "huber_delta = " << Number(c.huber_delta) << "\n";
}

uint64_t Fnv1a(const std::string& text) {
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

}  // namespace

std::string ToToml(const RunConfig& c) {
  std::ostringstream out;
  out << "# cher run configuration, fully resolved: every default written out.\n"
      << "[run]\n"
      << "env = " << Quoted(c.run.env) << "\n"
      << "algo = " << Quoted(c.run.algo) << "\n"
      << "seed = " << c.run.seed << "\n"
      << "steps = " << c.run.steps << "\n"
      << "actors = " << c.run.actors << "\n"
      << "run_id = " << Quoted(c.run.run_id) << "\n"
      << "lcm_url = " << Quoted(c.run.lcm_url) << "\n";
  out << "\n[env]\n";
  if (c.env.horizon) out << "horizon = " << *c.env.horizon << "\n";
  if (c.env.reward_scale) out << "reward_scale = " << Number(*c.env.reward_scale) << "\n";
  out << "\n[env.params]\n";
  for (const auto& [key, value] : c.env.params) out << key << " = " << Number(value) << "\n";
  const rl::RlConfig& a = c.algo;
  out << "\n[algo]\n"
      << "meta_period = " << a.meta_period << "\n"
      << "batch_size = " << a.batch_size << "\n"
      << "buffer_transitions = " << a.buffer_transitions << "\n"
      << "learning_starts = " << a.learning_starts << "\n"
      << "updates_per_step = " << Number(a.updates_per_step) << "\n"
      << "worker_actor_every = " << a.worker_actor_every << "\n"
      << "manager_critic_every = " << a.manager_critic_every << "\n"
      << "manager_actor_every = " << a.manager_actor_every << "\n"
      << "worker_bootstraps_at_termination = "
      << (a.worker_bootstraps_at_termination ? "true" : "false") << "\n"
      << "worker_samples_period_end = " << (a.worker_samples_period_end ? "true" : "false") << "\n";
  if (a.delta) {
    out << "delta = " << Number(*a.delta) << "\n";
  } else if (a.algo == rl::Algo::kCher) {
    out << "lambda = " << Number(a.lambda) << "\n";
  }
  out << "lambda_log_init = " << Number(a.lambda_log_init) << "\n"
      << "lambda_lr = " << Number(a.lambda_lr) << "\n"
      << "lambda_start_updates = " << a.lambda_start_updates << "\n"
      << "cg_form = " << Quoted(rl::CgFormName(a.cg_form)) << "\n"
      << "hiro_candidates = " << a.hiro_candidates << "\n"
      << "hac_test_rate = " << Number(a.hac_test_rate) << "\n"
      << "hac_threshold = " << Number(a.hac_threshold) << "\n"
      << "hac_hindsight_goal_fraction = " << Number(a.hac_hindsight_goal_fraction) << "\n"
      << "transfer_worker = " << Quoted(a.transfer_worker) << "\n";
  WriteTd3(out, "worker", a.worker);
  WriteTd3(out, "manager", a.manager);
  out << "\n[exploration]\n"
      << "random_steps = " << c.exploration.random_steps << "\n"
      << "noise = " << Number(c.exploration.noise) << "\n";
  out << "\n[actor]\n"
      << "chunk_steps = " << c.actor.chunk_steps << "\n"
      << "heartbeat_period_s = " << Number(c.actor.heartbeat_period_s) << "\n"
      << "learner_timeout_s = " << Number(c.actor.learner_timeout_s) << "\n";
  out << "\n[learner]\n"
      << "weights_every_updates = " << c.learner.weights_every_updates << "\n"
      << "weights_resend_s = " << Number(c.learner.weights_resend_s) << "\n"
      << "checkpoint_every_steps = " << c.learner.checkpoint_every_steps << "\n"
      << "checkpoint_replay = " << (c.learner.checkpoint_replay ? "true" : "false") << "\n"
      << "log_interval_s = " << Number(c.learner.log_interval_s) << "\n"
      << "credit_steps = " << c.learner.credit_steps << "\n"
      << "ingest_queue = " << c.learner.ingest_queue << "\n"
      << "threads = "
      << (c.learner.threads == 0 ? std::string("\"auto\"") : std::to_string(c.learner.threads))
      << "\n";
  // written only when set, so a config that waits (and its hash, and its journal) is as it was
  // before there was a choice
  if (c.learner.silent_actors_stop_s > 0) {
    out << "silent_actors_stop_s = " << Number(c.learner.silent_actors_stop_s) << "\n";
  }
  // likewise written only when set: "auto" decides by the URL, which the config holds
  if (c.learner.weights_fragment_bytes > 0) {
    out << "weights_fragment_bytes = " << c.learner.weights_fragment_bytes << "\n";
  }
  if (c.learner.weights_resend_copies > 0) {
    out << "weights_resend_copies = " << c.learner.weights_resend_copies << "\n";
  }
  // written only for bf16, so every fp32 config (and its hash, and its journal) is as it was
  // before there was a choice
  if (c.nn.precision != "fp32") out << "\n[nn]\nprecision = " << Quoted(c.nn.precision) << "\n";
  out << "\n[eval]\n"
      << "enabled = " << (c.eval.enabled ? "true" : "false") << "\n"
      << "every_steps = " << c.eval.every_steps << "\n"
      << "episodes = " << c.eval.episodes << "\n"
      << "stop_success = " << Number(c.eval.stop_success) << "\n"
      << "final_timeout_s = " << Number(c.eval.final_timeout_s) << "\n";
  out << "\n[cooperation]\n";
  if (c.cooperation.coop_ratio) out << "coop_ratio = " << Number(*c.cooperation.coop_ratio) << "\n";
  if (c.cooperation.reference_j) {
    out << "reference_j = " << Number(*c.cooperation.reference_j) << "\n";
  }
  out << "reference = " << Quoted(c.cooperation.reference) << "\n";
  if (!c.task.name.empty()) {
    const envs::EnvSpec& t = c.task;
    out << "\n# the environment's facts, so the learner needs no simulator\n[task]\n"
        << "name = " << Quoted(t.name) << "\n"
        << "obs_dim = " << t.obs_dim << "\n"
        << "context_dim = " << t.context_dim << "\n"
        << "action_low = " << List(t.action_low) << "\n"
        << "action_high = " << List(t.action_high) << "\n"
        << "goal_indices = " << List(t.goal_indices) << "\n"
        << "goal_low = " << List(t.goal_low) << "\n"
        << "goal_high = " << List(t.goal_high) << "\n"
        << "goal_mode = " << Quoted(GoalModeName(t.goal_mode)) << "\n"
        << "horizon = " << t.horizon << "\n"
        << "reward_scale = " << Number(t.reward_scale) << "\n"
        << "default_lambda = " << Number(t.default_lambda) << "\n"
        << "default_coop_ratio = " << Number(t.default_coop_ratio) << "\n"
        << "has_success = " << (t.has_success ? "true" : "false") << "\n"
        << "eval_extras = " << List(t.eval_extras) << "\n"
        << "info_names = " << List(t.info_names) << "\n"
        << "eval_targets = [";
    for (size_t i = 0; i < t.eval_targets.size(); ++i) {
      out << (i ? ", " : "") << List(t.eval_targets[i]);
    }
    out << "]\n";
    // written only where known, so a config resolved before tasks stated it reads back (and
    // hashes, and replays its journal) as it was written
    if (t.reward_bound > 0) out << "reward_bound = " << Number(t.reward_bound) << "\n";
    // only the visual tasks have these, so every other task's resolved config (and hash) is as it
    // was before they existed
    if (t.image_bytes() > 0) {
      out << "image_height = " << t.image_height << "\n"
          << "image_width = " << t.image_width << "\n";
    }
    if (!t.manager_hidden_obs.empty()) {
      out << "manager_hidden_obs = " << List(t.manager_hidden_obs) << "\n";
    }
  }
  return out.str();
}

int64_t ConfigHash(const RunConfig& config) {
  RunConfig copy = config;
  copy.run.run_id.clear();
  return static_cast<int64_t>(Fnv1a(ToToml(copy)));
}

}  // namespace cher::config
