#include "coordinator/sweep.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <toml++/toml.h>
#include <nlohmann/json.hpp>

#include "common/config/toml_text.h"
#include "common/util/check.h"
#include "common/util/csv.h"
#include "common/util/dir_lock.h"
#include "common/util/process.h"
#include "coordinator/report.h"
#include "coordinator/run_files.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
using nlohmann::json;

const char* const kResultsHeader =
    "run_id,env,algo,seed,lambda,delta,coop_ratio,steps,eval_success,eval_return,return_mean100,"
    "wall_s";

namespace {

std::string ReadText(const std::string& path) { return config::ReadTextFile(path, "sweep file"); }

template <typename T>
std::vector<T> ReadList(const toml::table& table, const char* key, const std::string& source) {
  std::vector<T> out;
  const toml::node* node = table.get(key);
  if (node == nullptr) return out;
  const toml::array* array = node->as_array();
  CHER_THROW_UNLESS(array != nullptr, source, ": 'sweep.", key, "' must be an array");
  for (const toml::node& item : *array) {
    if constexpr (std::is_same_v<T, std::string>) {
      CHER_THROW_UNLESS(item.is_string(), source, ": 'sweep.", key, "' must hold strings");
      out.push_back(item.as_string()->get());
    } else if constexpr (std::is_same_v<T, uint64_t>) {
      CHER_THROW_UNLESS(item.is_integer() && item.as_integer()->get() >= 0, source, ": 'sweep.",
                        key, "' must hold integers >= 0");
      out.push_back(static_cast<uint64_t>(item.as_integer()->get()));
    } else {
      CHER_THROW_UNLESS(item.is_number(), source, ": 'sweep.", key, "' must hold numbers");
      const double value = item.is_integer() ? static_cast<double>(item.as_integer()->get())
                                             : item.as_floating_point()->get();
      CHER_THROW_UNLESS(std::isfinite(value), source, ": 'sweep.", key,
                        "' must hold finite numbers, got ", value);
      out.push_back(value);
    }
  }
  return out;
}

std::string Short(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

// The paper's ρ for the sweep's environments (EnvSpec::default_coop_ratio), which must agree.
double PaperCoopRatio(const std::vector<std::string>& envs, const std::string& source) {
  CHER_THROW_UNLESS(!envs.empty(), source, ": 'sweep.envs' must list at least one env");
  std::optional<double> rho;
  for (const std::string& env : envs) {
    const double r = RegistrySpec(env, {}).default_coop_ratio;
    CHER_THROW_UNLESS(!rho || *rho == r, source, ": coop_ratios = \"paper\" means ρ ", *rho,
                      " for ", envs.front(), " but ", r, " for ", env,
                      ": give each its own sweep, or list the ratios");
    rho = r;
  }
  return *rho;
}

}  // namespace

int DefaultMaxParallel() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / 2);
}

SweepSpec ParseSweep(const std::string& text, const std::string& source) {
  const toml::table root = config::ParseToml(text, source);
  for (const auto& [key, node] : root) {
    CHER_THROW_UNLESS(key == "sweep" || key == "base", source, ": unknown table '", key.str(),
                      "'; known: sweep, base");
  }
  const toml::table* sweep = root["sweep"].as_table();
  CHER_THROW_UNLESS(sweep != nullptr, source, ": missing [sweep] table");
  static const std::set<std::string> known = {"name",        "envs",      "algos",
                                              "seeds",       "lambdas",   "deltas",
                                              "coop_ratios", "reference", "reference_seeds"};
  for (const auto& [key, node] : *sweep) {
    CHER_THROW_UNLESS(known.count(std::string(key.str())) != 0, source, ": unknown key 'sweep.",
                      key.str(),
                      "'; known: name, envs, algos, seeds, lambdas, deltas, coop_ratios, "
                      "reference, reference_seeds");
  }
  SweepSpec spec;
  spec.envs = ReadList<std::string>(*sweep, "envs", source);
  spec.algos = ReadList<std::string>(*sweep, "algos", source);
  spec.seeds = ReadList<uint64_t>(*sweep, "seeds", source);
  spec.lambdas = ReadList<double>(*sweep, "lambdas", source);
  spec.deltas = ReadList<double>(*sweep, "deltas", source);
  const toml::node* coop = sweep->get("coop_ratios");
  if (coop != nullptr && coop->is_string()) {
    CHER_THROW_UNLESS(coop->as_string()->get() == "paper", source,
                      ": 'sweep.coop_ratios' is a list of numbers or \"paper\", got \"",
                      coop->as_string()->get(), "\"");
    spec.coop_ratios = {PaperCoopRatio(spec.envs, source)};
  } else {
    spec.coop_ratios = ReadList<double>(*sweep, "coop_ratios", source);
  }
  spec.reference_seeds = ReadList<uint64_t>(*sweep, "reference_seeds", source);
  if (const toml::node* ref = sweep->get("reference")) {
    CHER_THROW_UNLESS(ref->is_string(), source, ": 'sweep.reference' must be a string");
    spec.reference = ref->as_string()->get();
  }
  CHER_THROW_UNLESS(!spec.envs.empty(), source, ": 'sweep.envs' must list at least one env");
  CHER_THROW_UNLESS(!spec.algos.empty(), source, ": 'sweep.algos' must list at least one algo");
  for (const std::string& env : spec.envs) {
    CHER_THROW_UNLESS(!env.empty() && env.size() <= config::kMaxNameChars, source,
                      ": 'sweep.envs' must hold names of 1 to ", config::kMaxNameChars,
                      " characters, got one of ", env.size());
  }
  for (const std::string& algo : spec.algos) {
    try {
      rl::ParseAlgo(algo.substr(0, config::kMaxNameChars + 1));
    } catch (const Error& e) {
      throw Error(source + ": 'sweep.algos': " + e.what());
    }
  }
  CHER_THROW_UNLESS(!spec.seeds.empty(), source, ": 'sweep.seeds' must list at least one seed");
  const int value_lists = !spec.lambdas.empty() + !spec.deltas.empty() + !spec.coop_ratios.empty();
  CHER_THROW_UNLESS(value_lists <= 1, source, ": set one of 'sweep.lambdas', 'sweep.deltas' and ",
                    "'sweep.coop_ratios', not ", value_lists);
  const bool has_cher = std::find(spec.algos.begin(), spec.algos.end(), "cher") != spec.algos.end();
  CHER_THROW_UNLESS(value_lists == 0 || has_cher, source,
                    ": λ, δ or cooperation ratios need \"cher\" in 'sweep.algos'");
  for (double rho : spec.coop_ratios) {
    CHER_THROW_UNLESS(rho >= 0 && rho < 1, source, ": 'sweep.coop_ratios' must be in [0, 1), got ",
                      rho);
  }
  CHER_THROW_UNLESS(
      spec.coop_ratios.empty() ? spec.reference.empty() && spec.reference_seeds.empty() : true,
      source, ": 'sweep.reference' and 'sweep.reference_seeds' go with coop_ratios");
  if (spec.reference_seeds.empty()) spec.reference_seeds = spec.seeds;

  toml::table base;
  if (const toml::node* node = root.get("base")) {
    CHER_THROW_UNLESS(node->is_table(), source, ": 'base' must be a table");
    base = *node->as_table();
  }
  std::ostringstream base_text;
  base_text << base;
  spec.base_toml = base_text.str();
  // the base is a run config: its keys are checked now, by name, before anything starts
  config::ParseRunConfig(spec.base_toml, source + " [base]");
  CHER_THROW_UNLESS(!base.contains("task"), source, ": [base.task] comes from the environment");
  std::ostringstream canonical;
  canonical << root;
  spec.canonical = canonical.str();
  return spec;
}

SweepSpec LoadSweep(const std::string& path) { return ParseSweep(ReadText(path), path); }

std::vector<SweepPoint> ExpandSweep(const SweepSpec& spec) {
  std::vector<SweepPoint> points;
  std::set<std::string> keys;
  auto add = [&](SweepPoint p) {
    p.key = p.env + "/" + p.algo + "/s" + std::to_string(p.seed);
    if (p.lambda) p.key += "/lambda=" + Short(*p.lambda);
    if (p.delta) p.key += "/delta=" + Short(*p.delta);
    if (p.coop_ratio) p.key += "/rho=" + Short(*p.coop_ratio);
    if (keys.insert(p.key).second) {
      points.push_back(p);
    } else if (p.reference) {
      for (SweepPoint& q : points) q.reference |= q.key == p.key;
    }
  };
  // the HRL references come first: cooperation points wait for them
  if (!spec.coop_ratios.empty() && spec.reference.empty()) {
    for (const std::string& env : spec.envs) {
      for (uint64_t seed : spec.reference_seeds) {
        SweepPoint p;
        p.env = env;
        p.algo = "hrl";
        p.seed = seed;
        p.reference = true;
        add(p);
      }
    }
  }
  // seed-major: every configuration of seed 0 runs before seed 1, so a sweep stopped part-way
  // holds complete comparisons of the seeds it reached
  for (const std::string& env : spec.envs) {
    for (uint64_t seed : spec.seeds) {
      for (const std::string& algo : spec.algos) {
        // the λ/δ/ρ dimension belongs to cher; other algorithms are one point per seed
        const bool cher = algo == "cher";
        const size_t values = cher ? std::max({spec.lambdas.size(), spec.deltas.size(),
                                               spec.coop_ratios.size(), size_t{1}})
                                   : 1;
        for (size_t v = 0; v < values; ++v) {
          SweepPoint p;
          p.env = env;
          p.algo = algo;
          p.seed = seed;
          if (cher && !spec.lambdas.empty()) p.lambda = spec.lambdas[v];
          if (cher && !spec.deltas.empty()) p.delta = spec.deltas[v];
          if (cher && !spec.coop_ratios.empty()) p.coop_ratio = spec.coop_ratios[v];
          add(p);
        }
      }
    }
  }
  return points;
}

void PrepareSweepDir(const std::string& sweep_dir, const std::string& sweep_text,
                     const SweepSpec& spec) {
  const fs::path dir(sweep_dir);
  fs::create_directories(dir);
  const fs::path file = dir / "sweep.toml";
  if (fs::exists(file)) {
    const SweepSpec existing = LoadSweep(file.string());
    CHER_THROW_UNLESS(existing.canonical == spec.canonical, "sweep directory '", sweep_dir,
                      "' holds another sweep (its sweep.toml differs from this one); use another "
                      "--out or the same sweep file");
    return;
  }
  const std::vector<std::string> runs = FindRunDirs(sweep_dir);
  CHER_THROW_UNLESS(runs.empty() && !IsRunDir(sweep_dir), "directory '", sweep_dir, "' holds ",
                    runs.size(), " runs but no sweep.toml; refusing to mix them with this sweep");
  WriteFileAtomically(file.string(), sweep_text);
}

std::map<std::string, std::string> AssignRunIds(const std::string& sweep_dir,
                                                const std::vector<SweepPoint>& points) {
  const fs::path dir(sweep_dir);
  fs::create_directories(dir);
  // a sweep's array tasks bind their run ids in turn
  const DirectoryLock lock =
      DirectoryLock::AcquireWaiting((dir / ".runs.lock").string(), "cher-coordinator sweep");
  std::map<std::string, std::string> ids;
  const fs::path file = dir / "runs.json";
  if (fs::exists(file)) {
    std::ifstream in(file);
    const json j = json::parse(in);
    for (const auto& [key, value] : j.items()) ids[key] = value.get<std::string>();
  }
  bool changed = false;
  std::random_device device;
  for (const SweepPoint& p : points) {
    if (ids.count(p.key)) continue;
    config::RunConfig c;
    c.run.env = p.env;
    c.run.algo = p.algo;
    c.run.seed = p.seed;
    ids[p.key] = config::MakeRunId(c, (static_cast<uint64_t>(device()) << 32) ^ device());
    changed = true;
  }
  if (changed) {
    json j = json::object();
    for (const auto& [key, id] : ids) j[key] = id;
    WriteFileAtomically(file.string(), j.dump(2) + "\n");
  }
  return ids;
}

PointAction ActionFor(const std::string& sweep_dir, const std::string& run_id) {
  const fs::path run = fs::path(sweep_dir) / run_id;
  if (fs::exists(run / "summary.json")) return PointAction::kSkip;
  if (IsRunDir(run.string())) return PointAction::kResume;
  return PointAction::kStart;
}

std::string PointConfigText(const SweepSpec& spec, const SweepPoint& point,
                            std::optional<double> reference_j, const std::string& reference) {
  toml::table table = config::ParseToml(spec.base_toml, "[base]");
  auto section = [&table](const char* name) -> toml::table& {
    if (!table.contains(name) || !table[name].is_table()) {
      table.insert_or_assign(name, toml::table{});
    }
    return *table[name].as_table();
  };
  toml::table& run = section("run");
  run.insert_or_assign("env", point.env);
  run.insert_or_assign("algo", point.algo);
  run.insert_or_assign("seed", static_cast<int64_t>(point.seed));
  toml::table& algo = section("algo");
  // the point's λ/δ replace whatever the base said about them
  if (point.lambda || point.delta || point.coop_ratio || point.algo != "cher") {
    algo.erase("lambda");
    algo.erase("delta");
  }
  if (point.lambda) algo.insert_or_assign("lambda", *point.lambda);
  if (point.delta) algo.insert_or_assign("delta", *point.delta);
  if (point.coop_ratio) {
    CHER_THROW_UNLESS(reference_j.has_value(), "point ", point.key,
                      " needs J from its HRL reference runs");
    algo.insert_or_assign("delta", (1.0 - *point.coop_ratio) * *reference_j);
    toml::table& coop = section("cooperation");
    coop.insert_or_assign("coop_ratio", *point.coop_ratio);
    coop.insert_or_assign("reference_j", *reference_j);
    coop.insert_or_assign("reference", reference);
  }
  if (algo.empty()) table.erase("algo");
  std::ostringstream out;
  out << "# sweep point " << point.key << "\n" << table << "\n";
  return out.str();
}

std::optional<double> SweepReferenceJ(const std::string& sweep_dir, const SweepSpec& spec,
                                      const std::vector<SweepPoint>& points,
                                      const std::map<std::string, std::string>& run_ids,
                                      const std::string& env, std::string* reference) {
  if (!spec.reference.empty()) {
    *reference = fs::absolute(spec.reference).lexically_normal().string();
    return ReferenceJ(spec.reference, env);
  }
  *reference = fs::absolute(sweep_dir).lexically_normal().string();
  double sum = 0;
  int count = 0;
  for (const SweepPoint& p : points) {
    if (!p.reference || p.env != env) continue;
    const fs::path run = fs::path(sweep_dir) / run_ids.at(p.key);
    if (!fs::exists(run / "summary.json")) return std::nullopt;
    const std::optional<double> j = FinalQWorker((run / "progress.csv").string());
    CHER_THROW_UNLESS(j.has_value(), "reference run ", run.string(),
                      " finished without q_worker values in progress.csv");
    sum += *j;
    ++count;
  }
  CHER_THROW_UNLESS(count > 0, "no HRL reference runs for environment '", env, "' in the sweep");
  return sum / count;
}

void CheckPointConfigs(const std::string& sweep_dir, const SweepSpec& spec,
                       const std::vector<SweepPoint>& points,
                       const std::map<std::string, std::string>& run_ids, const SpecProvider& specs,
                       int concurrent_runs, std::optional<int> only) {
  // each environment (and its options) built once, however many points it has
  std::map<std::string, envs::EnvSpec> built;
  const SpecProvider once = [&](const std::string& env, const envs::EnvOptions& options) {
    std::ostringstream key;
    key << env << " " << options.horizon.value_or(-1) << " " << options.reward_scale.value_or(-1);
    for (const auto& [name, value] : options.params) key << " " << name << "=" << value;
    auto found = built.find(key.str());
    if (found == built.end()) found = built.emplace(key.str(), specs(env, options)).first;
    return found->second;
  };
  const fs::path scratch =
      fs::path(sweep_dir) / "points" / (".check-" + std::to_string(::getpid()) + ".toml");
  fs::create_directories(scratch.parent_path());
  std::optional<std::string> refusal;
  for (size_t i = 0; i < points.size() && !refusal; ++i) {
    const SweepPoint& p = points[i];
    if (only && static_cast<int>(i) != *only) continue;
    if (ActionFor(sweep_dir, run_ids.at(p.key)) != PointAction::kStart) continue;
    try {
      // a stand-in J: the real one is known once the references have run, and checked then
      const std::optional<double> stand_in_j =
          p.coop_ratio ? std::optional<double>(-1.0) : std::nullopt;
      WriteFileAtomically(scratch.string(), PointConfigText(spec, p, stand_in_j, sweep_dir));
      TrainRequest request;
      request.config_file = scratch.string();
      config::RunConfig c = ResolveTrainConfig(request, FindConfigsDir(), once);
      if (c.learner.threads == 0) c.learner.threads = config::AutoLearnerThreads(concurrent_runs);
      config::CheckLearnerThreads(c);
    } catch (const std::exception& e) {
      // the scratch file's name means nothing to the reader: the point's does
      std::string why = e.what();
      for (size_t at; (at = why.find(scratch.string())) != std::string::npos;) {
        why.replace(at, scratch.string().size(), "[point]");
      }
      refusal = "sweep point " + std::to_string(i) + " (" + p.key + ") would be refused: " + why;
    }
  }
  std::error_code ec;
  fs::remove(scratch, ec);
  CHER_THROW_UNLESS(!refusal, *refusal);
}

int WriteResultsCsv(const std::string& sweep_dir, const std::vector<SweepPoint>& points,
                    const std::map<std::string, std::string>& run_ids) {
  std::ostringstream csv;
  csv << kResultsHeader << "\n";
  int rows = 0;
  for (const SweepPoint& p : points) {
    const auto it = run_ids.find(p.key);
    if (it == run_ids.end()) continue;
    const fs::path run = fs::path(sweep_dir) / it->second;
    if (!fs::exists(run / "summary.json")) continue;
    const RunSnapshot s = ReadRunSnapshot(run.string());
    const config::RunConfig c = config::LoadRunConfig((run / "config.toml").string());
    std::optional<double> lambda;
    if (c.algo.algo == rl::Algo::kHrl) lambda = 0.0;
    if (c.algo.algo == rl::Algo::kCher && !c.algo.delta) lambda = c.algo.lambda;
    // an absent or non-finite figure is an empty cell
    auto cell = [](const std::optional<double>& v) {
      return v && std::isfinite(*v) ? Cell(*v) : std::string();
    };
    csv << CsvLine({s.run_id, s.env, s.algo, std::to_string(s.seed), cell(lambda),
                    cell(c.algo.delta), cell(c.cooperation.coop_ratio), cell(s.steps),
                    cell(s.eval_success), cell(s.eval_return), cell(s.return_mean100),
                    cell(s.wall_s)})
        << "\n";
    ++rows;
  }
  WriteFileAtomically((fs::path(sweep_dir) / "results.csv").string(), csv.str());
  return rows;
}

}  // namespace cher::coordinator
