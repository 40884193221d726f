#include "common/config/run_config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "common/config/learner_memory.h"
#include "common/config/toml_text.h"
#include "common/nn/precision.h"
#include "common/transport/validation.h"
#include "common/util/check.h"
#include "common/util/rng.h"
#include "common/util/thread_pool.h"

namespace cher::config {
namespace {

// One TOML table being read: remembers which keys were taken, so the rest are errors.
class Section {
 public:
  Section(const toml::table* table, std::string path, const std::string* source)
      : table_(table), path_(std::move(path)), source_(source) {}

  // a nested table, empty when absent
  Section Sub(const char* key) {
    used_.insert(key);
    const toml::table* sub = nullptr;
    if (table_ != nullptr) {
      if (const toml::node* node = table_->get(key)) {
        sub = node->as_table();
        CHER_THROW_UNLESS(sub != nullptr, *source_, ": '", Name(key), "' must be a table");
      }
    }
    return Section(sub, Name(key), source_);
  }

  template <typename T>
  void Get(const char* key, T* out) {
    used_.insert(key);
    if (table_ == nullptr) return;
    const toml::node* node = table_->get(key);
    if (node == nullptr) return;
    Read(*node, key, out);
  }

  template <typename T>
  void GetOptional(const char* key, std::optional<T>* out) {
    used_.insert(key);
    if (table_ == nullptr) return;
    const toml::node* node = table_->get(key);
    if (node == nullptr) return;
    T value{};
    Read(*node, key, &value);
    *out = value;
  }

  // every key of the table as a number (for [env.params])
  void GetAllNumbers(std::map<std::string, double>* out) {
    if (table_ == nullptr) return;
    for (const auto& [key, node] : *table_) {
      double value = 0;
      Read(node, std::string(key.str()).c_str(), &value);
      (*out)[std::string(key.str())] = value;
      used_.insert(std::string(key.str()));
    }
  }

  // "auto" (read as 0) or a count of at least 1
  void GetAutoCount(const char* key, int* out) {
    used_.insert(key);
    if (table_ == nullptr) return;
    const toml::node* node = table_->get(key);
    if (node == nullptr) return;
    if (node->is_string() && node->as_string()->get() == "auto") {
      *out = 0;
      return;
    }
    if (!node->is_integer() || node->as_integer()->get() < 1) {
      WrongType(key, "\"auto\" or a positive integer");
    }
    Read(*node, key, out);
  }

  bool Has(const char* key) const { return table_ != nullptr && table_->get(key) != nullptr; }

  // unknown keys are errors naming the key, the file and what is known
  void Finish() const {
    if (table_ == nullptr) return;
    for (const auto& [key, node] : *table_) {
      const std::string name(key.str());
      if (used_.count(name) == 0) {
        std::string known;
        for (const auto& k : used_) known += (known.empty() ? "" : ", ") + k;
        CHER_THROW_UNLESS(false, *source_, ": unknown key '", Name(name.c_str()), "'",
                          path_.empty() ? "" : " in [" + path_ + "]", "; known: ", known);
      }
    }
  }

 private:
  std::string Name(const char* key) const { return path_.empty() ? key : path_ + "." + key; }

  [[noreturn]] void WrongType(const char* key, const char* expected) const {
    throw Error(internal::Concat(*source_, ": '", Name(key), "' must be ", expected));
  }

  void Read(const toml::node& node, const char* key, int64_t* out) const {
    if (!node.is_integer()) WrongType(key, "an integer");
    *out = node.as_integer()->get();
  }
  void Read(const toml::node& node, const char* key, uint64_t* out) const {
    int64_t v = 0;
    Read(node, key, &v);
    CHER_THROW_UNLESS(v >= 0, *source_, ": '", Name(key), "' must be >= 0, got ", v);
    *out = static_cast<uint64_t>(v);
  }
  void Read(const toml::node& node, const char* key, int* out) const {
    int64_t v = 0;
    Read(node, key, &v);
    CHER_THROW_UNLESS(v >= INT32_MIN && v <= INT32_MAX, *source_, ": '", Name(key),
                      "' is out of range: ", v);
    *out = static_cast<int>(v);
  }
  void Read(const toml::node& node, const char* key, double* out) const {
    if (node.is_integer()) {
      *out = static_cast<double>(node.as_integer()->get());
    } else if (node.is_floating_point()) {
      *out = node.as_floating_point()->get();
    } else {
      WrongType(key, "a number");
    }
  }
  void Read(const toml::node& node, const char* key, float* out) const {
    double v = 0;
    Read(node, key, &v);
    *out = static_cast<float>(v);
  }
  void Read(const toml::node& node, const char* key, bool* out) const {
    if (!node.is_boolean()) WrongType(key, "true or false");
    *out = node.as_boolean()->get();
  }
  void Read(const toml::node& node, const char* key, std::string* out) const {
    if (!node.is_string()) WrongType(key, "a string");
    const std::string& value = node.as_string()->get();
    // a path is the longest string a config holds; the text is not echoed, it may be huge
    CHER_THROW_UNLESS(value.size() <= kMaxPathChars, *source_, ": '", Name(key), "' is ",
                      value.size(), " characters long, expected at most ", kMaxPathChars);
    *out = value;
  }
  template <typename T>
  void Read(const toml::node& node, const char* key, std::vector<T>* out) const {
    const toml::array* array = node.as_array();
    if (array == nullptr) WrongType(key, "an array");
    out->clear();
    for (const toml::node& item : *array) {
      T value{};
      Read(item, key, &value);
      out->push_back(value);
    }
  }
  void Read(const toml::node& node, const char* key, std::vector<std::vector<double>>* out) const {
    const toml::array* array = node.as_array();
    if (array == nullptr) WrongType(key, "an array of arrays");
    out->clear();
    for (const toml::node& item : *array) {
      std::vector<double> row;
      Read(item, key, &row);
      out->push_back(row);
    }
  }

  const toml::table* table_;
  std::string path_;
  const std::string* source_;
  std::set<std::string> used_;
};

void ReadTd3(Section section, rl::Td3Config* c) {
  section.Get("hidden", &c->hidden);
  section.Get("actor_lr", &c->actor_lr);
  section.Get("critic_lr", &c->critic_lr);
  section.Get("gamma", &c->gamma);
  section.Get("tau", &c->tau);
  section.Get("target_noise", &c->target_noise);
  section.Get("target_noise_clip", &c->target_noise_clip);
  section.Get("huber_delta", &c->huber_delta);
  section.Finish();
}

}  // namespace

namespace {

void ReadRun(Section run, RunConfig* c) {
  run.Get("env", &c->run.env);
  run.Get("algo", &c->run.algo);
  run.Get("seed", &c->run.seed);
  run.Get("steps", &c->run.steps);
  run.Get("actors", &c->run.actors);
  run.Get("run_id", &c->run.run_id);
  run.Get("lcm_url", &c->run.lcm_url);
  run.Finish();
}

void ReadEnv(Section env, RunConfig* c) {
  env.GetOptional("horizon", &c->env.horizon);
  env.GetOptional("reward_scale", &c->env.reward_scale);
  Section params = env.Sub("params");
  params.GetAllNumbers(&c->env.params);
  params.Finish();
  env.Finish();
}

// @returns whether algo.learning_starts was given (else it follows exploration.random_steps)
bool ReadAlgo(Section algo, RunConfig* c) {
  c->algo.algo = rl::ParseAlgo(c->run.algo);
  algo.Get("meta_period", &c->algo.meta_period);
  algo.Get("batch_size", &c->algo.batch_size);
  algo.Get("buffer_transitions", &c->algo.buffer_transitions);
  const bool learning_starts_set = algo.Has("learning_starts");
  algo.Get("learning_starts", &c->algo.learning_starts);
  algo.Get("updates_per_step", &c->algo.updates_per_step);
  algo.Get("worker_actor_every", &c->algo.worker_actor_every);
  algo.Get("manager_critic_every", &c->algo.manager_critic_every);
  algo.Get("manager_actor_every", &c->algo.manager_actor_every);
  algo.Get("worker_bootstraps_at_termination", &c->algo.worker_bootstraps_at_termination);
  algo.Get("worker_samples_period_end", &c->algo.worker_samples_period_end);
  c->lambda_set = algo.Has("lambda");
  algo.Get("lambda", &c->algo.lambda);
  algo.GetOptional("delta", &c->algo.delta);
  algo.Get("lambda_log_init", &c->algo.lambda_log_init);
  algo.Get("lambda_lr", &c->algo.lambda_lr);
  algo.Get("lambda_start_updates", &c->algo.lambda_start_updates);
  std::string cg_form = rl::CgFormName(c->algo.cg_form);
  algo.Get("cg_form", &cg_form);
  c->algo.cg_form = rl::ParseCgForm(cg_form);
  algo.Get("hiro_candidates", &c->algo.hiro_candidates);
  algo.Get("hac_test_rate", &c->algo.hac_test_rate);
  algo.Get("hac_threshold", &c->algo.hac_threshold);
  algo.Get("hac_hindsight_goal_fraction", &c->algo.hac_hindsight_goal_fraction);
  algo.Get("transfer_worker", &c->algo.transfer_worker);
  ReadTd3(algo.Sub("worker"), &c->algo.worker);
  ReadTd3(algo.Sub("manager"), &c->algo.manager);
  algo.Finish();
  c->algo.seed = c->run.seed;
  return learning_starts_set;
}

void ReadExploration(Section exploration, bool learning_starts_set, RunConfig* c) {
  exploration.Get("random_steps", &c->exploration.random_steps);
  exploration.Get("noise", &c->exploration.noise);
  exploration.Finish();
  c->algo.hiro_action_noise = c->exploration.noise;  // HIRO scores the actions the actors noised
  // h-baselines updates nothing during its random steps
  if (!learning_starts_set) c->algo.learning_starts = c->exploration.random_steps;
}

void ReadActor(Section actor, RunConfig* c) {
  actor.Get("chunk_steps", &c->actor.chunk_steps);
  actor.Get("heartbeat_period_s", &c->actor.heartbeat_period_s);
  actor.Get("learner_timeout_s", &c->actor.learner_timeout_s);
  actor.Finish();
}

void ReadLearner(Section learner, RunConfig* c) {
  learner.Get("weights_every_updates", &c->learner.weights_every_updates);
  learner.Get("weights_resend_s", &c->learner.weights_resend_s);
  learner.GetAutoCount("weights_fragment_bytes", &c->learner.weights_fragment_bytes);
  learner.GetAutoCount("weights_resend_copies", &c->learner.weights_resend_copies);
  learner.Get("checkpoint_every_steps", &c->learner.checkpoint_every_steps);
  learner.Get("checkpoint_replay", &c->learner.checkpoint_replay);
  learner.Get("log_interval_s", &c->learner.log_interval_s);
  learner.Get("credit_steps", &c->learner.credit_steps);
  learner.Get("ingest_queue", &c->learner.ingest_queue);
  learner.Get("silent_actors_stop_s", &c->learner.silent_actors_stop_s);
  learner.GetAutoCount("threads", &c->learner.threads);
  learner.Finish();
}

void ReadNn(Section nn, RunConfig* c) {
  nn.Get("precision", &c->nn.precision);
  nn.Finish();
}

void ReadEval(Section eval, RunConfig* c) {
  eval.Get("enabled", &c->eval.enabled);
  eval.Get("every_steps", &c->eval.every_steps);
  eval.Get("episodes", &c->eval.episodes);
  eval.Get("stop_success", &c->eval.stop_success);
  eval.Get("final_timeout_s", &c->eval.final_timeout_s);
  eval.Finish();
}

void ReadCooperation(Section coop, RunConfig* c) {
  coop.GetOptional("coop_ratio", &c->cooperation.coop_ratio);
  coop.GetOptional("reference_j", &c->cooperation.reference_j);
  coop.Get("reference", &c->cooperation.reference);
  coop.Finish();
}

// [task]: the environment's facts, which the coordinator fills from the real environment
void ReadTask(Section task, const std::string& source, RunConfig* c) {
  task.Get("name", &c->task.name);
  task.Get("obs_dim", &c->task.obs_dim);
  task.Get("context_dim", &c->task.context_dim);
  task.Get("action_low", &c->task.action_low);
  task.Get("action_high", &c->task.action_high);
  task.Get("goal_indices", &c->task.goal_indices);
  task.Get("goal_low", &c->task.goal_low);
  task.Get("goal_high", &c->task.goal_high);
  std::string goal_mode = GoalModeName(c->task.goal_mode);
  task.Get("goal_mode", &goal_mode);
  CHER_THROW_UNLESS(goal_mode == "relative" || goal_mode == "absolute", source,
                    ": 'task.goal_mode' must be \"relative\" or \"absolute\", got '", goal_mode,
                    "'");
  c->task.goal_mode =
      goal_mode == "relative" ? envs::GoalMode::kRelative : envs::GoalMode::kAbsolute;
  task.Get("horizon", &c->task.horizon);
  task.Get("reward_scale", &c->task.reward_scale);
  task.Get("default_lambda", &c->task.default_lambda);
  task.Get("default_coop_ratio", &c->task.default_coop_ratio);
  task.Get("reward_bound", &c->task.reward_bound);
  task.Get("has_success", &c->task.has_success);
  task.Get("eval_extras", &c->task.eval_extras);
  task.Get("info_names", &c->task.info_names);
  task.Get("eval_targets", &c->task.eval_targets);
  task.Get("image_height", &c->task.image_height);
  task.Get("image_width", &c->task.image_width);
  task.Get("manager_hidden_obs", &c->task.manager_hidden_obs);
  task.Finish();
  if (!c->task.name.empty()) c->algo.reward_scale = c->task.reward_scale;
}

}  // namespace

const char* GoalModeName(envs::GoalMode mode) {
  return mode == envs::GoalMode::kRelative ? "relative" : "absolute";
}

RunConfig ParseRunConfig(const std::string& text, const std::string& source) {
  toml::table root = ParseToml(text, source);
  RunConfig c;
  Section top(&root, "", &source);
  ReadRun(top.Sub("run"), &c);
  ReadEnv(top.Sub("env"), &c);
  const bool learning_starts_set = ReadAlgo(top.Sub("algo"), &c);
  ReadExploration(top.Sub("exploration"), learning_starts_set, &c);
  ReadActor(top.Sub("actor"), &c);
  ReadLearner(top.Sub("learner"), &c);
  ReadNn(top.Sub("nn"), &c);
  ReadEval(top.Sub("eval"), &c);
  ReadCooperation(top.Sub("cooperation"), &c);
  ReadTask(top.Sub("task"), source, &c);
  top.Finish();
  Validate(c, source);
  c.algo.worker.precision = c.algo.manager.precision = nn::ParsePrecision(c.nn.precision);
  return c;
}

RunConfig LoadRunConfig(const std::string& path) {
  return ParseRunConfig(ReadTextFile(path, "config file"), path);
}

int AutoLearnerThreads(int concurrent_runs) {
  const int share = AvailableCpus() / std::max(concurrent_runs, 1);
  return std::clamp(share, 1, kMaxAutoLearnerThreads);
}

void CheckLearnerThreads(const RunConfig& config) {
  const int cpus = AvailableCpus();
  CHER_THROW_UNLESS(config.learner.threads <= cpus, "'learner.threads' is ", config.learner.threads,
                    " but this process may run on ", cpus, " CPU", cpus == 1 ? "" : "s",
                    " (its affinity mask); use at most ", cpus, " or \"auto\"");
}

namespace {

// A value as a message shows it: finite ones shortest, non-finite ones as inf, -inf, nan.
std::string Show(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.7g", value);
  return text;
}

// The checks of one config, each naming `source`, the key, the range and the value that came.
class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}

  // lo <= value <= hi
  void Count(const std::string& key, int64_t value, int64_t lo, int64_t hi) const {
    CHER_THROW_UNLESS(value >= lo && value <= hi, source_, ": '", key, "' must be in [", lo, ", ",
                      hi, "], got ", value);
  }
  // finite and lo <= value <= hi
  void Within(const std::string& key, double value, double lo, double hi) const {
    CHER_THROW_UNLESS(std::isfinite(value) && value >= lo && value <= hi, source_, ": '", key,
                      "' must be finite in [", Show(lo), ", ", Show(hi), "], got ", Show(value));
  }
  // finite and 0 < value <= hi
  void Positive(const std::string& key, double value, double hi) const {
    CHER_THROW_UNLESS(std::isfinite(value) && value > 0 && value <= hi, source_, ": '", key,
                      "' must be finite in (0, ", Show(hi), "], got ", Show(value));
  }
  void Finite(const std::string& key, double value) const {
    CHER_THROW_UNLESS(std::isfinite(value), source_, ": '", key, "' must be finite, got ",
                      Show(value));
  }
  // at most `max` characters (the text itself is not repeated: it may be huge)
  void Text(const std::string& key, const std::string& value, size_t max) const {
    CHER_THROW_UNLESS(value.size() <= max, source_, ": '", key, "' is ", value.size(),
                      " characters long, expected at most ", max);
  }
  // a list of lo to hi values
  void Size(const std::string& key, size_t size, size_t lo, size_t hi) const {
    CHER_THROW_UNLESS(size >= lo && size <= hi, source_, ": '", key, "' must hold ", lo, " to ", hi,
                      " values, got ", size);
  }
  void Name(const std::string& key, const std::string& value) const {
    CHER_THROW_UNLESS(!value.empty(), source_, ": '", key, "' must not be empty");
    Text(key, value, kMaxNameChars);
  }
  void Names(const std::string& key, const std::vector<std::string>& values) const {
    Size(key, values.size(), 0, kMaxListValues);
    for (const std::string& value : values) Name(key, value);
  }
  void FiniteList(const std::string& key, const std::vector<double>& values) const {
    Size(key, values.size(), 0, kMaxListValues);
    for (double value : values) Finite(key, value);
  }

 private:
  const std::string& source_;
};

void CheckTd3(const Checker& check, const std::string& level, const rl::Td3Config& c,
              const std::string& source) {
  const std::string key = "algo." + level + ".";
  const bool layers_ok =
      !c.hidden.empty() && c.hidden.size() <= kMaxHiddenLayers &&
      std::all_of(c.hidden.begin(), c.hidden.end(), [](int w) { return w >= 1 && w <= kMaxWidth; });
  std::string got;
  for (const int width : c.hidden) got += (got.empty() ? "" : ", ") + std::to_string(width);
  CHER_THROW_UNLESS(layers_ok, source, ": '", key, "hidden' must list 1 to ", kMaxHiddenLayers,
                    " layers of 1 to ", kMaxWidth, " units, got [", got, "]");
  for (const auto& [name, lr] : {std::pair{"actor_lr", c.actor_lr}, {"critic_lr", c.critic_lr}}) {
    CHER_THROW_UNLESS(std::isfinite(lr) && lr > 0 && lr <= 1, source, ": '", key, name, "' is ",
                      Show(lr), ": learning rates must be in (0, 1]");
  }
  check.Positive(key + "gamma", c.gamma, 1);
  check.Positive(key + "tau", c.tau, 1);
  // fractions of the half-range: 10 is noise far past the action bounds it is clipped to
  check.Within(key + "target_noise", c.target_noise, 0, 10);
  check.Within(key + "target_noise_clip", c.target_noise_clip, 0, 10);
  check.Positive(key + "huber_delta", c.huber_delta, 1e6);
}

void CheckAlgo(const Checker& check, const RunConfig& c, const std::string& source) {
  const rl::RlConfig& a = c.algo;
  check.Count("algo.meta_period", a.meta_period, 1, 1000);
  check.Count("algo.batch_size", a.batch_size, 1, kMaxBatchSize);
  check.Count("algo.buffer_transitions", a.buffer_transitions, a.meta_period,
              kMaxBufferTransitions);
  check.Count("algo.learning_starts", a.learning_starts, 0, rl::kMaxSteps);
  check.Positive("algo.updates_per_step", a.updates_per_step, 100);
  for (const auto& [name, every] : {std::pair{"worker_actor_every", a.worker_actor_every},
                                    {"manager_critic_every", a.manager_critic_every},
                                    {"manager_actor_every", a.manager_actor_every}}) {
    check.Count(std::string("algo.") + name, every, 1, 1'000'000);
  }
  check.Within("algo.lambda_log_init", a.lambda_log_init, -50, 50);
  check.Positive("algo.lambda_lr", a.lambda_lr, 1);
  check.Count("algo.lambda_start_updates", a.lambda_start_updates, 0, rl::kMaxSteps);
  check.Count("algo.hiro_candidates", a.hiro_candidates, 2, 1000);
  check.Within("algo.hac_test_rate", a.hac_test_rate, 0, 1);
  check.Positive("algo.hac_threshold", a.hac_threshold, 1e6);
  check.Within("algo.hac_hindsight_goal_fraction", a.hac_hindsight_goal_fraction, 0, 1);
  CheckTd3(check, "worker", a.worker, source);
  CheckTd3(check, "manager", a.manager, source);
}

// [task]: the environment's facts as the coordinator wrote them
void CheckTask(const Checker& check, const envs::EnvSpec& t) {
  check.Name("task.name", t.name);
  check.Count("task.obs_dim", t.obs_dim, 1, kMaxListValues);
  check.Count("task.context_dim", t.context_dim, 0, kMaxListValues);
  check.Size("task.action_low", t.action_low.size(), 1, kMaxListValues);
  check.Size("task.action_high", t.action_high.size(), t.action_low.size(), t.action_low.size());
  check.FiniteList("task.action_low", t.action_low);
  check.FiniteList("task.action_high", t.action_high);
  for (const int index : t.goal_indices) check.Count("task.goal_indices", index, 0, t.obs_dim - 1);
  check.Size("task.goal_low", t.goal_low.size(), t.goal_indices.size(), t.goal_indices.size());
  check.Size("task.goal_high", t.goal_high.size(), t.goal_indices.size(), t.goal_indices.size());
  check.FiniteList("task.goal_low", t.goal_low);
  check.FiniteList("task.goal_high", t.goal_high);
  check.Count("task.horizon", t.horizon, 1, kMaxHorizon);
  check.Positive("task.reward_scale", t.reward_scale, 1e6);
  check.Within("task.default_lambda", t.default_lambda, 0, rl::kMaxLambda);
  check.Within("task.default_coop_ratio", t.default_coop_ratio, 0, 1);
  check.Within("task.reward_bound", t.reward_bound, 0, 1e9);
  check.Names("task.eval_extras", t.eval_extras);
  check.Names("task.info_names", t.info_names);
  check.Size("task.eval_targets", t.eval_targets.size(), 0, kMaxListValues);
  for (const std::vector<double>& target : t.eval_targets) {
    check.FiniteList("task.eval_targets", target);
  }
  check.Count("task.image_height", t.image_height, 0, kMaxImageSide);
  check.Count("task.image_width", t.image_width, 0, kMaxImageSide);
  for (const int index : t.manager_hidden_obs) {
    check.Count("task.manager_hidden_obs", index, 0, t.obs_dim - 1);
  }
}

}  // namespace

void Validate(const RunConfig& c, const std::string& source) {
  auto fail_unless = [&source](bool ok, const std::string& key, const std::string& why) {
    CHER_THROW_UNLESS(ok, source, ": '", key, "' ", why);
  };
  const Checker check(source);
  fail_unless(c.run.steps > 0 && c.run.steps <= rl::kMaxSteps, "run.steps",
              "must be positive and at most " + std::to_string(rl::kMaxSteps) + ", got " +
                  std::to_string(c.run.steps));
  const std::optional<double>& rho = c.cooperation.coop_ratio;
  fail_unless(!rho || (std::isfinite(*rho) && *rho >= 0 && *rho < 1), "cooperation.coop_ratio",
              "must be in [0, 1), got " + (rho ? std::to_string(*rho) : std::string()));
  const std::optional<double>& j = c.cooperation.reference_j;
  fail_unless(!j || std::isfinite(*j), "cooperation.reference_j",
              "must be finite, got " + (j ? std::to_string(*j) : std::string()));
  fail_unless(!(c.lambda_set && c.algo.delta), "algo.lambda",
              "and 'algo.delta' are both set: a fixed λ or a target δ, not both");
  fail_unless(c.algo.algo == rl::Algo::kCher || (!c.algo.delta && !c.lambda_set), "algo.lambda",
              std::string("and 'algo.delta' apply to cher only, not ") + rl::AlgoName(c.algo.algo));
  fail_unless(c.learner.credit_steps >= c.actor.chunk_steps, "learner.credit_steps",
              "must be at least actor.chunk_steps");
  // [run]: names, the seed, the URL
  check.Count("run.actors", c.run.actors, 1, 64);
  check.Name("run.env", c.run.env);
  check.Name("run.algo", c.run.algo);
  CHER_THROW_UNLESS(c.run.seed <= kMaxSeed, source, ": 'run.seed' must be in [0, ", kMaxSeed,
                    "] (its run id must fit ", kMaxRunIdChars, " characters), got ", c.run.seed);
  check.Text("run.run_id", c.run.run_id, kMaxRunIdChars);
  check.Text("run.lcm_url", c.run.lcm_url, kMaxUrlChars);
  fail_unless(c.run.lcm_url.rfind("udpm://", 0) == 0 || c.run.lcm_url.rfind("memq://", 0) == 0,
              "run.lcm_url", "must be a udpm:// or memq:// URL, got '" + c.run.lcm_url + "'");
  // [env]
  if (c.env.horizon) check.Count("env.horizon", *c.env.horizon, 1, kMaxHorizon);
  if (c.env.reward_scale) check.Positive("env.reward_scale", *c.env.reward_scale, 1e6);
  for (const auto& [name, value] : c.env.params) {
    check.Text("env.params' key '" + name.substr(0, 16) + "…", name, kMaxNameChars);
    check.Finite("env.params." + name, value);
  }
  // [exploration] (before [algo]: learning_starts follows random_steps): σ is a fraction of the
  // half-range; 10 is far past the bounds it is clipped to
  check.Count("exploration.random_steps", c.exploration.random_steps, 0, rl::kMaxSteps);
  check.Positive("exploration.noise", c.exploration.noise, 10);
  CheckAlgo(check, c, source);
  // [actor]: timeouts up to a day, which outlasts any resume
  check.Count("actor.chunk_steps", c.actor.chunk_steps, 1, 1000);
  check.Positive("actor.heartbeat_period_s", c.actor.heartbeat_period_s, 3600);
  check.Positive("actor.learner_timeout_s", c.actor.learner_timeout_s, kMaxTimeoutS);
  // [learner]: a checkpoint every N >= 1 steps (there is no "off": a run checkpoints at its end,
  // so N past run.steps gives that one only)
  check.Count("learner.weights_every_updates", c.learner.weights_every_updates, 1, rl::kMaxSteps);
  check.Positive("learner.weights_resend_s", c.learner.weights_resend_s, 3600);
  // (whether the run's policy then fits Limits::max_fragments is the learner's check when it
  // starts: transport::WeightsFragmentPayload)
  check.Count("learner.weights_fragment_bytes", c.learner.weights_fragment_bytes, 0,
              transport::kMaxFragmentPayload);
  CHER_THROW_UNLESS(c.learner.weights_fragment_bytes == 0 ||
                        c.learner.weights_fragment_bytes >= transport::kMinFragmentPayload,
                    source, ": 'learner.weights_fragment_bytes' must be \"auto\" or in [",
                    transport::kMinFragmentPayload, ", ", transport::kMaxFragmentPayload, "], got ",
                    c.learner.weights_fragment_bytes);
  check.Count("learner.weights_resend_copies", c.learner.weights_resend_copies, 0, 10);
  check.Count("learner.checkpoint_every_steps", c.learner.checkpoint_every_steps, 1, rl::kMaxSteps);
  check.Positive("learner.log_interval_s", c.learner.log_interval_s, kMaxTimeoutS);
  check.Count("learner.credit_steps", c.learner.credit_steps, c.actor.chunk_steps, 1'000'000);
  check.Count("learner.ingest_queue", c.learner.ingest_queue, 16, 1'000'000);
  check.Within("learner.silent_actors_stop_s", c.learner.silent_actors_stop_s, 0, kMaxTimeoutS);
  check.Count("learner.threads", c.learner.threads, 0, kMaxLearnerThreads);
  // [nn]: the precisions there are kernels for (whether this CPU runs them is Resolve's check)
  CHER_THROW_UNLESS(c.nn.precision == "fp32" || c.nn.precision == "bf16", source,
                    ": 'nn.precision' must be \"fp32\" or \"bf16\", got '",
                    c.nn.precision.substr(0, kMaxNameChars), "'");
  // [eval]: an evaluation is episodes × targets × horizon steps
  check.Count("eval.every_steps", c.eval.every_steps, 1, rl::kMaxSteps);
  check.Count("eval.episodes", c.eval.episodes, 1, 1000);
  check.Within("eval.stop_success", c.eval.stop_success, 0, 1);
  check.Positive("eval.final_timeout_s", c.eval.final_timeout_s, kMaxTimeoutS);
  // [cooperation]
  check.Text("cooperation.reference", c.cooperation.reference, kMaxPathChars);
  if (!c.task.name.empty()) CheckTask(check, c.task);
  try {
    c.algo.Validate();
  } catch (const Error& e) {
    CHER_THROW_UNLESS(false, source, ": [algo] ", e.what());
  }
  if (c.algo.delta) check.Within("algo.delta", *c.algo.delta, -kMaxAbsDelta, kMaxAbsDelta);
}

void Resolve(const envs::EnvSpec& spec, RunConfig* c) {
  CHER_THROW_UNLESS(spec.name == c->run.env, "environment spec '", spec.name,
                    "' does not match run.env '", c->run.env, "'");
  c->task = spec;
  c->algo.reward_scale = spec.reward_scale;
  if (!c->lambda_set && !c->algo.delta) c->algo.lambda = spec.default_lambda;
  if (c->algo.algo == rl::Algo::kHrl) c->algo.lambda = 0.0;
  c->algo.seed = c->run.seed;
  Validate(*c, "resolved config");
  CheckLearnerMemory(*c, MachineMemoryBytes());
  nn::CheckPrecisionAvailable(c->algo.worker.precision);
}

TransitionChunk ChunkHeaderOf(const RunConfig& config) {
  const rl::TaskShape shape = TaskOf(config).shape;
  TransitionChunk header;
  header.run_id = config.run.run_id;
  header.env_name = config.run.env;
  header.config_hash = ConfigHash(config);
  header.obs_dim = shape.obs_dim;
  header.context_dim = shape.context_dim;
  header.goal_dim = shape.goal_dim;
  header.action_dim = shape.action_dim;
  return header;
}

rl::TaskSpec TaskOf(const RunConfig& config) {
  CHER_THROW_UNLESS(!config.task.name.empty(),
                    "the config has no [task] section: resolve it against its environment first");
  return rl::TaskFromSpec(config.task, config.algo.algo);
}

std::vector<std::string> PaperRangeNotes(const RunConfig& c) {
  std::vector<std::string> notes;
  if (c.algo.algo != rl::Algo::kCher) return notes;
  std::ostringstream note;
  if (!c.algo.delta && (c.algo.lambda < kPaperLambdaLow || c.algo.lambda > kPaperLambdaHigh)) {
    note << "fixed λ = " << c.algo.lambda << " is outside the paper's grid [" << kPaperLambdaLow
         << ", " << kPaperLambdaHigh << "] (paper default for " << c.run.env << ": "
         << c.task.default_lambda << ")";
    notes.push_back(note.str());
  }
  const std::optional<double>& rho = c.cooperation.coop_ratio;
  if (rho && (*rho < kPaperCoopRatioLow || *rho > kPaperCoopRatioHigh)) {
    note.str("");
    note << "cooperation ratio ρ = " << *rho << " is outside the paper's grid ["
         << kPaperCoopRatioLow << ", " << kPaperCoopRatioHigh << "] (paper choice for " << c.run.env
         << ": " << c.task.default_coop_ratio << ")";
    notes.push_back(note.str());
  }
  return notes;
}

std::string MakeRunId(const RunConfig& config, uint64_t random) {
  char hex[8];
  std::snprintf(hex, sizeof hex, "%06llx",
                static_cast<unsigned long long>(Rng::Mix(random) & 0xffffff));
  std::string id =
      config.run.env + "-" + config.run.algo + "-s" + std::to_string(config.run.seed) + "-" + hex;
  CHER_THROW_UNLESS(id.size() <= kMaxRunIdChars, "run id '", id, "' is longer than ",
                    kMaxRunIdChars, " characters");
  return id;
}

}  // namespace cher::config
