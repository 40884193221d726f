#include "coordinator/run_setup.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "common/config/toml_text.h"
#include "common/envs/registry.h"
#include "common/util/check.h"
#include "common/util/csv.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

std::string ReadText(const std::string& path) { return config::ReadTextFile(path, "config file"); }

// one layer: a TOML table and the name errors give for it
struct Layer {
  toml::table table;
  std::string source;
};

// the overlay's key wins; tables merge key by key
void Merge(toml::table* base, const toml::table& overlay) {
  for (const auto& [key, node] : overlay) {
    toml::node* existing = base->get(key);
    if (existing != nullptr && existing->is_table() && node.is_table()) {
      Merge(existing->as_table(), *node.as_table());
    } else {
      node.visit([&](const auto& n) { base->insert_or_assign(key, n); });
    }
  }
}

// the value of run.<key> in a layer, if it is a string
std::optional<std::string> RunString(const toml::table& table, const char* key) {
  if (auto value = table["run"][key].value<std::string>()) return *value;
  return std::nullopt;
}

bool AlgoHas(const toml::table& table, const char* key) {
  const toml::table* algo = table["algo"].as_table();
  return algo != nullptr && algo->contains(key);
}

void AlgoErase(toml::table* table, const char* key) {
  if (toml::table* algo = (*table)["algo"].as_table()) algo->erase(key);
}

// --set section.key=value: the value in TOML syntax, else taken as a bare string
Layer SetLayer(const std::vector<std::string>& sets) {
  Layer layer{{}, "--set"};
  for (const std::string& set : sets) {
    const size_t eq = set.find('=');
    CHER_THROW_UNLESS(eq != std::string::npos && eq > 0, "--set '", set,
                      "': expected section.key=value");
    const std::string path = set.substr(0, eq);
    const std::string value = set.substr(eq + 1);
    toml::table parsed;
    try {
      parsed = toml::parse("v = " + value);
    } catch (const toml::parse_error&) {
      parsed.insert_or_assign("v", value);
    }
    // build the nested tables of the dotted path
    toml::table* at = &layer.table;
    size_t start = 0;
    while (true) {
      const size_t dot = path.find('.', start);
      const std::string part = path.substr(start, dot == std::string::npos ? dot : dot - start);
      CHER_THROW_UNLESS(!part.empty(), "--set '", set, "': empty name in '", path, "'");
      if (dot == std::string::npos) {
        parsed.get("v")->visit([&](const auto& n) { at->insert_or_assign(part, n); });
        break;
      }
      toml::node* next = at->get(part);
      if (next == nullptr || !next->is_table()) {
        at->insert_or_assign(part, toml::table{});
        next = at->get(part);
      }
      at = next->as_table();
      start = dot + 1;
    }
  }
  return layer;
}

// parses one layer alone, so its errors name its file (ParseAlgo's message does not by itself)
void CheckLayer(const std::string& text, const std::string& source) {
  try {
    config::ParseRunConfig(text, source);
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.rfind(source, 0) == 0) throw;
    throw Error(source + ": " + what);
  }
}

std::string ToText(const toml::table& table) {
  std::ostringstream out;
  out << table;
  return out.str();
}

fs::path ExecutableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path(".") : exe.parent_path();
}

bool IsDirectory(const fs::path& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

}  // namespace

envs::EnvSpec RegistrySpec(const std::string& env, const envs::EnvOptions& options) {
  return envs::MakeEnvironment(env, options)->spec();
}

std::string FindConfigsDir() {
  if (const char* dir = std::getenv("CHER_CONFIGS_DIR"); dir != nullptr && *dir != '\0') {
    CHER_THROW_UNLESS(IsDirectory(dir), "CHER_CONFIGS_DIR='", dir, "' is not a directory");
    return dir;
  }
  for (const fs::path& candidate : {ExecutableDir() / ".." / ".." / "configs",
                                    ExecutableDir() / ".." / "configs", fs::path("configs")}) {
    if (IsDirectory(candidate)) return fs::weakly_canonical(candidate).string();
  }
  CHER_THROW_UNLESS(false, "cannot find the shipped configs/ directory (looked beside ",
                    ExecutableDir().string(), " and in ./configs); set CHER_CONFIGS_DIR");
  return {};
}

config::RunConfig ResolveTrainConfig(const TrainRequest& request, const std::string& configs_dir,
                                     const SpecProvider& specs) {
  // the user's layers first: they decide which shipped file is the base
  std::vector<Layer> upper;
  if (!request.config_file.empty()) {
    const std::string text = ReadText(request.config_file);
    CheckLayer(text, request.config_file);
    upper.push_back({config::ParseToml(text, request.config_file), request.config_file});
  }

  Layer flags{{}, "command line"};
  toml::table run;
  if (request.env) run.insert_or_assign("env", *request.env);
  if (request.algo) run.insert_or_assign("algo", *request.algo);
  if (request.seed) run.insert_or_assign("seed", static_cast<int64_t>(*request.seed));
  if (request.actors) run.insert_or_assign("actors", static_cast<int64_t>(*request.actors));
  if (request.steps) run.insert_or_assign("steps", *request.steps);
  if (!run.empty()) flags.table.insert_or_assign("run", run);
  CHER_THROW_UNLESS(!(request.lambda && request.delta), "command line: --lambda and --delta ",
                    "are both set: a fixed λ or a target δ, not both");
  CHER_THROW_UNLESS(!request.coop_ratio || (!request.lambda && !request.delta),
                    "command line: --coop-ratio derives δ; it excludes --lambda and --delta");
  CHER_THROW_UNLESS(request.coop_ratio.has_value() == !request.reference.empty(),
                    "command line: --coop-ratio and --reference go together");
  toml::table algo;
  if (request.lambda) algo.insert_or_assign("lambda", *request.lambda);
  if (request.delta) algo.insert_or_assign("delta", *request.delta);
  if (!algo.empty()) flags.table.insert_or_assign("algo", algo);
  upper.push_back(std::move(flags));

  Layer sets = SetLayer(request.sets);
  CheckLayer(ToText(sets.table), "--set");
  upper.push_back(std::move(sets));

  // which shipped file: the uppermost layer naming env / algo wins
  std::string env = "point-maze";
  std::string algo_name = "cher";
  for (const Layer& layer : upper) {
    if (auto e = RunString(layer.table, "env")) env = *e;
    if (auto a = RunString(layer.table, "algo")) algo_name = *a;
  }
  const fs::path base_path = fs::path(configs_dir) / (env + "-" + algo_name + ".toml");
  if (!fs::exists(base_path)) {
    std::string known;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(configs_dir, ec)) {
      if (entry.path().extension() == ".toml") {
        known += (known.empty() ? "" : ", ") + entry.path().stem().string();
      }
    }
    CHER_THROW_UNLESS(false, "no shipped configuration for environment '", env, "' and algorithm '",
                      algo_name, "' (", base_path.string(), " does not exist); known: ", known);
  }
  const std::string base_text = ReadText(base_path.string());
  CheckLayer(base_text, base_path.string());
  toml::table merged = config::ParseToml(base_text, base_path.string());

  // layers in order; λ and δ replace each other
  std::string sources = base_path.string();
  for (const Layer& layer : upper) {
    if (AlgoHas(layer.table, "lambda")) AlgoErase(&merged, "delta");
    if (AlgoHas(layer.table, "delta")) AlgoErase(&merged, "lambda");
    Merge(&merged, layer.table);
    if (!layer.table.empty()) sources += " + " + layer.source;
  }

  // a cooperation ratio turns into δ from the HRL reference of the same environment
  if (request.coop_ratio) {
    const double rho = *request.coop_ratio;
    CHER_THROW_UNLESS(rho >= 0.0 && rho < 1.0, "command line: --coop-ratio must be in [0, 1), got ",
                      rho);
    const double j = ReferenceJ(request.reference, env);
    AlgoErase(&merged, "lambda");
    if (!merged.contains("algo")) merged.insert_or_assign("algo", toml::table{});
    merged["algo"].as_table()->insert_or_assign("delta", (1.0 - rho) * j);
    toml::table coop;
    coop.insert_or_assign("coop_ratio", rho);
    coop.insert_or_assign("reference_j", j);
    coop.insert_or_assign("reference", fs::absolute(request.reference).lexically_normal().string());
    merged.insert_or_assign("cooperation", coop);
  }
  CHER_THROW_UNLESS(!merged.contains("task"), sources,
                    ": [task] is filled from the environment; do not set it");

  config::RunConfig config = config::ParseRunConfig(ToText(merged), sources);
  config::Resolve(specs(config.run.env, config.env), &config);
  return config;
}

std::optional<double> FinalQWorker(const std::string& progress_csv) {
  const CsvTable table = CsvTable::Read(progress_csv);
  const std::vector<double> steps = table.Numbers("steps");
  const std::vector<double> q = table.Numbers("q_worker");
  double last = 0;
  for (double s : steps) {
    if (std::isfinite(s)) last = std::max(last, s);
  }
  double sum = 0;
  int count = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    if (std::isfinite(steps[i]) && std::isfinite(q[i]) && steps[i] >= 0.9 * last) {
      sum += q[i];
      ++count;
    }
  }
  if (count == 0) return std::nullopt;
  return sum / count;
}

double ReferenceJ(const std::string& reference, const std::string& env) {
  CHER_THROW_UNLESS(IsDirectory(reference), "reference '", reference, "' is not a directory");
  std::vector<fs::path> runs;
  if (fs::exists(fs::path(reference) / "config.toml")) {
    runs.push_back(reference);
  } else {
    for (const auto& entry : fs::directory_iterator(reference)) {
      if (fs::exists(entry.path() / "config.toml")) runs.push_back(entry.path());
    }
  }
  std::sort(runs.begin(), runs.end());
  double sum = 0;
  int count = 0;
  std::string seen;
  for (const fs::path& run : runs) {
    const config::RunConfig c = config::LoadRunConfig((run / "config.toml").string());
    if (c.run.algo != "hrl" || c.run.env != env) continue;
    const std::optional<double> j = FinalQWorker((run / "progress.csv").string());
    if (!j) continue;
    sum += *j;
    ++count;
    seen += (seen.empty() ? "" : ", ") + run.filename().string();
  }
  CHER_THROW_UNLESS(count > 0, "reference '", reference, "' holds no hrl run of environment '", env,
                    "' with q_worker values in progress.csv");
  return sum / count;
}

}  // namespace cher::coordinator
