#include "coordinator/run_files.h"

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/nn/precision.h"
#include "common/util/check.h"
#include "common/util/csv.h"
#include "common/util/process.h"
#include "coordinator/display.h"
#include "coordinator/divergence.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool PidAlive(pid_t pid) { return pid > 0 && (::kill(pid, 0) == 0 || errno == EPERM); }

std::optional<json> ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in.good()) return std::nullopt;
  try {
    return json::parse(in);
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

json Optional(const std::optional<double>& value) {
  return value && std::isfinite(*value) ? json(*value) : json(nullptr);
}

int RestartsBefore(const EarlierSegments& earlier, const std::string& name) {
  const auto it = earlier.restarts.find(name);
  return it == earlier.restarts.end() ? 0 : it->second;
}

// a field of a damaged file as a message shows it: printable, and short
std::string Shown(const std::string& field) {
  std::string out;
  for (unsigned char c : field.substr(0, 40)) {
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return field.size() > 40 ? out + "…" : out;
}

// Summary.json, when the run has one. @throws cher::Error when it is there but not JSON.
std::optional<json> ReadSummary(const fs::path& root) {
  const fs::path path = root / "summary.json";
  std::ifstream in(path);
  if (!in.good()) return std::nullopt;
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    CHER_THROW_UNLESS(false, path.string(), " is damaged (not JSON: ", e.what(), ")");
  }
  return std::nullopt;
}

bool Close(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a)); }

// The final figures summary.json recorded when the run finished must still be what eval.csv
// and progress.csv say: a bit flipped in a figure since, or a row lost, is named.
void CheckAgainstSummary(const fs::path& root, const json& summary, const CsvTable& eval,
                         const CsvTable& progress, int64_t target_steps) {
  const std::string eval_path = (root / "eval.csv").string();
  if (const auto steps = summary.find("steps"); steps != summary.end() && steps->is_number()) {
    const std::optional<double> last = progress.Last("steps");
    CHER_THROW_UNLESS(last && Close(*last, steps->get<double>()), (root / "progress.csv").string(),
                      " ends at step ", last ? Decimal(*last, 0) : std::string("(none)"),
                      " where summary.json records ", Decimal(steps->get<double>(), 0),
                      ": the file was changed after the run finished, or is damaged");
  }
  const auto final_eval = summary.find("final_eval");
  if (final_eval == summary.end() || !final_eval->is_object()) return;
  const std::optional<size_t> row = FinalEvalRow(eval, progress, target_steps);
  CHER_THROW_UNLESS(row.has_value(), eval_path,
                    " holds no final evaluation where summary.json records one (step ",
                    Decimal(final_eval->value("steps", 0.0), 0),
                    "): the file was changed after the run finished, or is damaged");
  for (const char* column :
       {"steps", "weights_version", "episodes", "success_rate", "average_return"}) {
    const auto recorded = final_eval->find(column);
    if (recorded == final_eval->end() || !recorded->is_number()) continue;
    const double in_file = eval.Numbers(column)[*row];
    CHER_THROW_UNLESS(Close(in_file, recorded->get<double>()), eval_path,
                      "'s final evaluation (row ", *row + 1, ") has ", column, " ",
                      std::isfinite(in_file) ? Decimal(in_file, 6) : std::string("(none)"),
                      " where summary.json records ", Decimal(recorded->get<double>(), 6),
                      ": the file was changed after the run finished, or is damaged");
  }
}

}  // namespace

CsvTable ReadCompleteCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in.good()) return {};
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  if (text.empty()) return {};
  // cher's writers end every row with a newline: a last line without one was cut mid-write
  if (text.back() != '\n') {
    const size_t last_break = text.find_last_of('\n');
    const size_t from = last_break == std::string::npos ? 0 : last_break + 1;
    CHER_THROW_UNLESS(false, path, " is cut at byte ", text.size(), ": its last row (from byte ",
                      from, ", '", Shown(text.substr(from)),
                      "') has no newline, a row torn mid-write");
  }
  std::vector<std::string> header;
  size_t line_number = 0;
  for (size_t offset = 0; offset < text.size();) {
    const size_t end = text.find('\n', offset);
    const std::string line = text.substr(offset, end - offset);
    ++line_number;
    if (!line.empty() && line != "\r") {
      const std::vector<std::string> fields = SplitCsvLine(line);
      if (header.empty()) {
        header = fields;
      } else {
        CHER_THROW_UNLESS(fields.size() == header.size(), path, " is damaged at byte ", offset,
                          " (line ", line_number, "): ", fields.size(),
                          " fields where its header has ", header.size());
        for (size_t i = 0; i < fields.size(); ++i) {
          CHER_THROW_UNLESS(fields[i].empty() || ParseNumber(fields[i]).has_value(), path,
                            " is damaged at byte ", offset, " (line ", line_number,
                            "): ", Shown(header[i]), " is '", Shown(fields[i]), "', not a number");
        }
      }
    }
    offset = end + 1;
  }
  return CsvTable::Parse(text);
}

std::optional<double> RunSnapshot::eta_s() const {
  if (finished || !steps || !steps_per_s || *steps_per_s <= 0) return std::nullopt;
  return std::max(0.0, (static_cast<double>(target_steps) - *steps) / *steps_per_s);
}

bool IsRunDir(const std::string& dir) {
  std::error_code ec;
  return fs::is_regular_file(fs::path(dir) / "config.toml", ec);
}

std::vector<std::string> FindRunDirs(const std::string& dir) {
  if (IsRunDir(dir)) return {dir};
  std::vector<std::string> runs;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory() && IsRunDir(entry.path().string())) {
      runs.push_back(entry.path().string());
    }
  }
  std::sort(runs.begin(), runs.end());
  return runs;
}

std::optional<FinalEvalSummary> ReadFinalEval(const std::string& dir,
                                              const std::vector<std::string>& extras) {
  const fs::path path = fs::path(dir) / "final_eval.csv";
  if (!fs::exists(path)) return std::nullopt;
  const CsvTable table = CsvTable::Read(path.string());
  CHER_THROW_UNLESS(!table.empty() && table.Find("episode_set") && table.Find("return"),
                    path.string(), " holds no episodes");
  const size_t set = *table.Find("episode_set");
  FinalEvalSummary out;
  out.episode_set = table.rows().front()[set];
  const std::vector<double> policy_steps = table.Numbers("policy_steps");
  out.policy_steps = static_cast<int64_t>(policy_steps.front());
  std::map<double, int> per_target;
  for (double target : table.Numbers("target")) ++per_target[target];
  out.episodes_per_target = per_target.empty() ? 0 : per_target.begin()->second;
  out.has_targets = !per_target.empty() && per_target.begin()->first >= 0;
  for (size_t i = 0; i < table.rows().size(); ++i) {
    CHER_THROW_UNLESS(table.rows()[i][set] == out.episode_set && policy_steps[i] == policy_steps[0],
                      path.string(), " mixes episode sets or policies (row ", i + 1, ")");
  }
  auto mean = [&table](const std::string& column) {
    double sum = 0;
    const std::vector<double> v = table.Numbers(column);
    for (double x : v) sum += x;
    return sum / static_cast<double>(v.size());
  };
  const bool has_success = table.Numbers("success").front() == table.Numbers("success").front();
  if (has_success) out.success = mean("success");
  out.ret = mean("return");
  for (const std::string& name : extras) out.extras.emplace_back(name, mean(name));
  return out;
}

RunSnapshot ReadRunSnapshot(const std::string& dir) {
  const fs::path root(dir);
  const config::RunConfig c = config::LoadRunConfig((root / "config.toml").string());
  RunSnapshot s;
  s.dir = dir;
  s.run_id = c.run.run_id;
  s.env = c.run.env;
  s.algo = c.run.algo;
  s.seed = c.run.seed;
  s.target_steps = c.run.steps;
  s.port = 0;
  if (c.algo.algo == rl::Algo::kCher) {
    if (c.algo.delta) {
      s.delta = c.algo.delta;
    } else {
      s.fixed_lambda = c.algo.lambda;
    }
  } else if (c.algo.algo == rl::Algo::kHrl) {
    s.fixed_lambda = 0.0;
  }
  s.coop_ratio = c.cooperation.coop_ratio;
  s.precision = nn::PrecisionName(c.algo.worker.precision);
  s.learner_threads = c.learner.threads;
  s.notes = config::PaperRangeNotes(c);

  // A finished run's files are complete: a row cut mid-write or a field that is no number is
  // damage, named. While a learner may still append, a last line without its newline is the
  // row being written (or the one a kill cut, which a resume sets aside), and left out.
  const std::optional<json> summary = ReadSummary(root);
  auto read_csv = [&](const char* name) {
    const std::string path = (root / name).string();
    return summary ? ReadCompleteCsv(path) : CsvTable::Read(path);
  };
  const CsvTable progress = read_csv("progress.csv");
  s.steps = progress.Last("steps");
  s.steps_per_s = progress.Last("steps_per_s");
  std::error_code ec;
  const auto written = fs::last_write_time(root / "progress.csv", ec);
  if (!ec) {
    s.progress_age_s =
        std::chrono::duration<double>(fs::file_time_type::clock::now() - written).count();
  }
  s.silent_after_s = 3 * c.learner.log_interval_s;
  s.return_mean100 = progress.Last("return_mean100");
  s.lambda = progress.Last("lambda");
  s.learner_cpu_s = progress.Last("learner_cpu_s");
  const CsvTable eval = read_csv("eval.csv");
  if (summary) CheckAgainstSummary(root, *summary, eval, progress, c.run.steps);
  s.eval_success = eval.Last("success_rate");
  s.eval_return = eval.Last("average_return");
  s.has_final_eval = FinalEvalRow(eval, progress, c.run.steps).has_value();
  s.has_success = c.task.has_success;
  if (s.has_success) s.eval_targets = c.task.eval_targets;
  for (const std::string& name : c.task.eval_extras)
    s.eval_extras.emplace_back(name, eval.Last(name));
  if (const auto divergence = FindDivergence(progress, BoundsOf(c))) {
    s.diverged_at_step = divergence->first;
    s.diverged = divergence->second;
  }
  s.final_eval = ReadFinalEval(dir, c.task.eval_extras);

  if (std::optional<json> pids = ReadJson(root / "pids.json")) {
    s.host = pids->value("host", "");
    s.coordinator_pid = pids->value("coordinator_pid", 0);
    s.port = pids->value("port", 0);
    s.wall_s = pids->value("wall_s", 0.0);
    const bool here = s.host == HostName();
    s.coordinator_alive = here && PidAlive(s.coordinator_pid);
    s.stop_reason = pids->value("stop_reason", std::string());
    for (const json& p : pids->value("processes", json::array())) {
      ProcessEntry entry;
      entry.name = p.value("name", "");
      entry.pid = p.value("pid", 0);
      entry.alive = here && p.value("running", false) && s.coordinator_alive && PidAlive(entry.pid);
      s.processes.push_back(entry);
    }
  }
  if (summary) {
    s.finished = true;
    if (s.diverged.empty() && c.eval.enabled && eval.rows().empty()) {
      s.diverged = "finished without an evaluation (eval.csv has no row)";
    }
    if (summary->contains("wall_s") && (*summary)["wall_s"].is_number()) {
      s.wall_s = (*summary)["wall_s"].get<double>();
    }
  }
  return s;
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long total = std::lround(seconds);
  char buffer[32];
  if (total >= 3600) {
    std::snprintf(buffer, sizeof buffer, "%ldh%02ldm", total / 3600, (total / 60) % 60);
  } else if (total >= 60) {
    std::snprintf(buffer, sizeof buffer, "%ldm%02lds", total / 60, total % 60);
  } else {
    std::snprintf(buffer, sizeof buffer, "%lds", total);
  }
  return buffer;
}

std::string ProgressLine(const RunSnapshot& s) {
  auto or_dash = [](const std::optional<double>& v, int digits) {
    return v && std::isfinite(*v) ? Decimal(*v, digits) : std::string("-");
  };
  std::string line = "steps " + or_dash(s.steps, 0) + "/" + std::to_string(s.target_steps);
  line += "  " + or_dash(s.steps_per_s, 0) + " steps/s";
  line += "  return " + or_dash(s.return_mean100, 2);
  line += "  eval " + or_dash(s.eval_success, 2);
  line += "  λ " + or_dash(s.lambda, 4);
  const std::optional<double> eta = s.eta_s();
  line += "  ETA " + (eta ? FormatDuration(*eta) : std::string("-"));
  return line;
}

EarlierSegments ReadEarlierSegments(const std::string& run_dir) {
  EarlierSegments earlier;
  const std::optional<json> pids = ReadJson(fs::path(run_dir) / "pids.json");
  if (!pids) return earlier;
  earlier.wall_s = pids->value("wall_s", 0.0);
  // a pids.json from before segments were counted holds one
  earlier.count = pids->value("segments", 1);
  for (const json& p : pids->value("processes", json::array())) {
    earlier.restarts[p.value("name", "")] += p.value("restarts", 0);
  }
  return earlier;
}

void WritePidsJson(const std::string& run_dir, int port, double wall_s,
                   const std::vector<ChildStatus>& children, const std::string& stop_reason,
                   const EarlierSegments& earlier) {
  json out;
  out["host"] = HostName();
  out["coordinator_pid"] = ::getpid();
  out["port"] = port;
  out["wall_s"] = wall_s;
  json processes = json::array();
  for (const ChildStatus& c : children) {
    processes.push_back({{"name", c.name},
                         {"pid", c.pid},
                         {"running", c.state == ChildState::kRunning},
                         {"starts", c.starts},
                         {"restarts", c.restarts + RestartsBefore(earlier, c.name)},
                         {"last_exit", c.last_exit_text}});
  }
  out["processes"] = processes;
  out["segments"] = earlier.count + 1;
  if (!stop_reason.empty()) out["stop_reason"] = stop_reason;
  WriteFileAtomically((fs::path(run_dir) / "pids.json").string(), out.dump(2) + "\n");
}

std::optional<size_t> FinalEvalRow(const CsvTable& eval, const CsvTable& progress,
                                   int64_t target_steps) {
  if (eval.empty()) return std::nullopt;
  const std::vector<double> steps = eval.Numbers("steps");
  const std::optional<double> reached = progress.Last("steps");
  // a run that stopped before its budget (eval.stop_success) ends on its last evaluation
  const double final_step =
      reached && *reached < static_cast<double>(target_steps) ? steps.back() : target_steps;
  for (size_t i = steps.size(); i-- > 0;) {
    if (steps[i] >= final_step) return i;
  }
  return std::nullopt;
}

void WriteSummaryJson(const std::string& run_dir, const config::RunConfig& config, double wall_s,
                      const std::vector<ChildStatus>& children, const std::string& stop_reason,
                      const EarlierSegments& earlier) {
  const fs::path root(run_dir);
  const CsvTable progress = CsvTable::Read((root / "progress.csv").string());
  const CsvTable eval = CsvTable::Read((root / "eval.csv").string());
  const CsvTable transport = CsvTable::Read((root / "transport.csv").string());

  json out;
  out["run_id"] = config.run.run_id;
  out["env"] = config.run.env;
  out["algo"] = config.run.algo;
  out["seed"] = config.run.seed;
  out["target_steps"] = config.run.steps;
  out["steps"] = Optional(progress.Last("steps"));
  out["episodes"] = Optional(progress.Last("episodes"));
  out["wall_s"] = wall_s;
  out["stop_reason"] = stop_reason;
  out["return_mean100"] = Optional(progress.Last("return_mean100"));
  out["lambda"] = Optional(progress.Last("lambda"));
  out["delta"] = config.algo.delta ? json(*config.algo.delta) : json(nullptr);
  out["learner_threads"] = config.learner.threads;
  out["precision"] = config.nn.precision;  // runs of one comparison share it
  // the learner's sends the system refused; the actors' refused chunks are the transport's lost
  out["publish_refused_learner"] = Optional(progress.Last("publish_refused"));
  // the learner's CPU seconds over its segments (none from a build before the column)
  out["learner_cpu_s"] = Optional(progress.Last("learner_cpu_s"));
  // the final evaluation is the one at the final step (or, for a run that stopped early on its
  // success, the evaluation that stopped it); a run without it says so
  const std::optional<size_t> final_row = FinalEvalRow(eval, progress, config.run.steps);
  if (!final_row) {
    out["final_eval"] = nullptr;
  } else {
    auto at = [&](const char* column) {
      const std::vector<double> values = eval.Numbers(column);
      return Optional(values[*final_row]);
    };
    out["final_eval"] = {{"steps", at("steps")},
                         {"weights_version", at("weights_version")},
                         {"episodes", at("episodes")},
                         {"success_rate", at("success_rate")},
                         {"average_return", at("average_return")}};
  }

  // peak resident memory per process name, over all its incarnations (ru_maxrss is in KiB)
  json rss;
  json restarts;
  struct rusage self {};
  ::getrusage(RUSAGE_SELF, &self);
  rss["coordinator"] = static_cast<double>(self.ru_maxrss) / 1024.0;
  for (const ChildStatus& c : children) {
    rss[c.name] = static_cast<double>(c.peak_rss_kb) / 1024.0;
    restarts[c.name] = c.restarts + RestartsBefore(earlier, c.name);
  }
  out["peak_rss_mb"] = rss;
  out["restarts"] = restarts;
  out["segments"] = earlier.count + 1;

  // transport totals: counts summed over (actor, incarnation) rows, staleness as its maximum,
  // weights versions as the first and last heard (a row's −1 says it heard none: the
  // unattributed row); the columns that name a row (its actor, incarnations, host) or a time
  // (last_heard_s) are no counts
  json totals;
  totals["rows"] = transport.rows().size();
  for (const std::string& column : transport.header()) {
    if (column == "actor" || column == "incarnation" || column == "learner_incarnation" ||
        column == "host" || column == "last_heard_s") {
      continue;
    }
    const std::vector<double> values = transport.Numbers(column);
    enum class Fold { kSum, kMax, kMin } fold = Fold::kSum;
    if (column.find("staleness") != std::string::npos || column == "last_version") {
      fold = Fold::kMax;
    }
    if (column == "first_version") fold = Fold::kMin;
    const bool is_version = column == "first_version" || column == "last_version";
    double total = fold == Fold::kMax ? -INFINITY : fold == Fold::kMin ? INFINITY : 0.0;
    bool any = false;
    for (double v : values) {
      if (!std::isfinite(v) || (is_version && v < 0)) continue;
      total = fold == Fold::kMax   ? std::max(total, v)
              : fold == Fold::kMin ? std::min(total, v)
                                   : total + v;
      any = true;
    }
    const bool staleness = column.find("staleness") != std::string::npos;
    if (any) totals[staleness ? column + "_max" : column] = total;
  }
  // the segments the run's learner ran in (a resume is one more), as transport.csv counts them
  std::set<std::string> segments;
  if (const auto at = transport.Find("learner_incarnation")) {
    for (const auto& row : transport.rows()) segments.insert(row[*at]);
  }
  totals["learner_segments"] = segments.size();
  out["transport"] = totals;
  WriteFileAtomically((root / "summary.json").string(), out.dump(2) + "\n");
}

}  // namespace cher::coordinator
