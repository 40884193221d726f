#include "coordinator/report.h"

#include <unistd.h>
#include <algorithm>

#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include "common/util/check.h"
#include "common/util/csv.h"
#include "common/util/run_program.h"
#include "coordinator/display.h"
#include "coordinator/report_tables.h"
#include "coordinator/trajectory_figures.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

using Series = std::vector<std::pair<double, double>>;

Series ReadSeries(const fs::path& csv, const char* x_name, const char* y_name) {
  const CsvTable table = CsvTable::Read(csv.string());
  const std::vector<double> x = table.Numbers(x_name);
  const std::vector<double> y = table.Numbers(y_name);
  Series out;
  for (size_t i = 0; i < x.size(); ++i) {
    if (std::isfinite(x[i]) && std::isfinite(y[i])) out.emplace_back(x[i], y[i]);
  }
  return out;
}

// a file-name-safe form of a label
std::string Slug(const std::string& label) {
  std::string out;
  for (unsigned char c : label) {
    if (std::isalnum(c) || c == '.' || c == '-') {
      out += static_cast<char>(c);
    } else if (!out.empty() && out.back() != '_') {
      out += '_';
    }
  }
  return out.empty() ? "run" : out;
}

void WriteData(const fs::path& path, const std::vector<std::array<double, 6>>& rows) {
  std::ostringstream out;
  out << "# steps mean std runs min max\n";
  for (const auto& r : rows) {
    out << r[0] << " " << r[1] << " " << r[2] << " " << r[3] << " " << r[4] << " " << r[5] << "\n";
  }
  WriteReportFile(path, out.str());
}

// one curve of a plot: a data file with (steps, mean, std, runs, min, max) rows
struct Curve {
  fs::path data;
  std::string title;
  double lowest = 0;  // over the means and the bands: what a log axis must hold
  double highest = 0;
  bool dashed = false;  // a run that diverged, drawn apart from its configuration's mean
};

// a horizontal line (δ) drawn on a plot
struct Level {
  double value = 0;
  std::string title;
};

enum class YScale { kLinear, kLog };

void Plot(const fs::path& png, const std::string& title, const std::string& ylabel,
          const std::vector<Curve>& curves, const std::vector<Level>& levels, bool bands,
          YScale scale, const std::string& xlabel = "environment steps") {
  if (curves.empty()) return;
  const fs::path script = fs::path(png).replace_extension(".gp");
  // gnuplot runs in the report's folder (RunGnuplot): the files are named from there
  const fs::path here = script.parent_path();
  std::ostringstream gp;
  gp << "set terminal " << GnuplotTerminal() << " size 900,540\n"
     << "set output " << GnuplotFile(here, png) << "\n"
     << "set title " << GnuplotQuoted(title) << " noenhanced\n"
     << "set xlabel " << GnuplotQuoted(xlabel) << "\nset ylabel " << GnuplotQuoted(ylabel)
     << " noenhanced\n"
     << "set grid\nset key below noenhanced\nset format x '%.1s%c'\n"
     << "set style fill transparent solid 0.2 noborder\n";
  if (scale == YScale::kLog) gp << "set logscale y\nset format y '%.0e'\n";
  std::string plot = "plot ";
  for (size_t i = 0; i < curves.size(); ++i) {
    const std::string file = GnuplotFile(here, curves[i].data);
    const int color = static_cast<int>(i % 8) + 1;
    if (bands && !curves[i].dashed) {
      plot += file + " using 1:5:6 with filledcurves lc " + std::to_string(color) + " notitle, ";
    }
    plot += file + " using 1:2 with " +
            (curves[i].dashed ? "lines dt 2 lw 2" : "linespoints lw 2 pt 7 ps 0.5") + " lc " +
            std::to_string(color) + " title " + GnuplotQuoted(curves[i].title) + ", ";
  }
  for (const Level& level : levels) {
    plot += Decimal(level.value, 6) + " with lines dt 2 lw 2 title " + GnuplotQuoted(level.title) +
            ", ";
  }
  plot.resize(plot.size() - 2);
  gp << plot << "\n";
  WriteReportFile(script, gp.str());
  RunGnuplot(script, png);
}

// the plots of one group of runs (one configuration, or several side by side)
struct Group {
  std::string label;
  std::vector<RunSnapshot> runs;
};

double EvalBin(const RunSnapshot& run) {
  const config::RunConfig c = config::LoadRunConfig((fs::path(run.dir) / "config.toml").string());
  return static_cast<double>(c.eval.every_steps);
}

double ProgressBin(const RunSnapshot& run) {
  return std::max(1.0, static_cast<double>(run.target_steps) / 50.0);
}

// curves of `y` from `csv` for each group, binned across its runs
std::vector<Curve> GroupCurves(const std::vector<Group>& groups, const fs::path& data_dir,
                               const char* csv, const char* y, bool eval_bins) {
  std::vector<Curve> curves;
  auto add = [&](const std::vector<Series>& series, double bin, const std::string& name,
                 const std::string& title, bool dashed) {
    const auto rows = MeanStdOverRuns(series, bin);
    if (rows.empty()) return;
    const fs::path data = data_dir / (Slug(name) + "." + y + ".dat");
    WriteData(data, rows);
    Curve curve{data, title, rows.front()[1], rows.front()[1], dashed};
    for (const auto& r : rows) {
      curve.lowest = std::min({curve.lowest, r[1], r[4]});
      curve.highest = std::max({curve.highest, r[1], r[5]});
    }
    curves.push_back(curve);
  };
  for (const Group& group : groups) {
    const double bin = eval_bins ? EvalBin(group.runs.front()) : ProgressBin(group.runs.front());
    // a run that diverged is no part of its configuration's mean: it is drawn apart, dashed
    std::vector<Series> series;
    for (const RunSnapshot& run : group.runs) {
      if (!run.diverged.empty()) continue;
      series.push_back(ReadSeries(fs::path(run.dir) / csv, "steps", y));
    }
    const std::string n =
        series.size() > 1 ? " (" + std::to_string(series.size()) + " seeds)" : std::string();
    add(series, bin, group.label, group.label + n, false);
    for (const RunSnapshot& run : group.runs) {
      if (run.diverged.empty()) continue;
      const std::string at =
          run.diverged_at_step ? " at step " + Decimal(*run.diverged_at_step, 0) : std::string();
      add({ReadSeries(fs::path(run.dir) / csv, "steps", y)}, bin, run.run_id,
          group.label + " s" + std::to_string(run.seed) + ", diverged" + at, true);
    }
  }
  return curves;
}

// eval.csv's `y` against the learner's wall-clock seconds: each evaluation placed at the wall
// time progress.csv logged when the run had taken its steps (linear between the logged rows)
Series WallClockSeries(const fs::path& run_dir, const char* y) {
  // a progress.csv without wall_s (older runs) gives no rows, so no curve
  const Series wall = ReadSeries(run_dir / "progress.csv", "steps", "wall_s");
  Series out;
  for (const auto& [steps, value] : ReadSeries(run_dir / "eval.csv", "steps", y)) {
    const auto after = std::find_if(wall.begin(), wall.end(),
                                    [steps](const auto& row) { return row.first >= steps; });
    if (after == wall.end()) continue;
    double seconds = after->second;
    if (after != wall.begin() && after->first > steps) {
      const auto& before = *(after - 1);
      seconds = before.second + (after->second - before.second) * (steps - before.first) /
                                    (after->first - before.first);
    }
    out.emplace_back(seconds, value);
  }
  return out;
}

// the curves of eval.csv's `y` over wall-clock time for each group (the paper's Visual Ant Maze
// figure on duration), binned at a 50th of the longest run
std::vector<Curve> WallClockCurves(const std::vector<Group>& groups, const fs::path& data_dir,
                                   const char* y) {
  std::vector<std::vector<Series>> by_group;
  double longest = 0;
  for (const Group& group : groups) {
    by_group.emplace_back();
    for (const RunSnapshot& run : group.runs) {
      by_group.back().push_back(WallClockSeries(run.dir, y));
      if (!by_group.back().back().empty()) {
        longest = std::max(longest, by_group.back().back().back().first);
      }
    }
  }
  std::vector<Curve> curves;
  if (longest <= 0) return curves;
  for (size_t g = 0; g < groups.size(); ++g) {
    const auto rows = MeanStdOverRuns(by_group[g], longest / 50.0);
    if (rows.empty()) continue;
    const fs::path data = data_dir / (Slug(groups[g].label) + "." + y + ".wall.dat");
    WriteData(data, rows);
    Curve curve{data, groups[g].label, rows.front()[1], rows.front()[1]};
    curves.push_back(curve);
  }
  return curves;
}

// λ's curves: the configurations without a λ (TD3, HRL: zero throughout) left out, and a log
// axis where λ spans two decades or more (a dynamic λ runs from 1e-5 to several units)
std::vector<Curve> LambdaCurves(std::vector<Curve> curves, YScale* scale) {
  std::erase_if(curves, [](const Curve& c) { return c.lowest == 0 && c.highest == 0; });
  double lowest = std::numeric_limits<double>::infinity(), highest = 0;
  for (const Curve& c : curves) {
    lowest = std::min(lowest, c.lowest);
    highest = std::max(highest, c.highest);
  }
  *scale =
      !curves.empty() && lowest > 0 && highest >= 100 * lowest ? YScale::kLog : YScale::kLinear;
  return curves;
}

}  // namespace

std::string GnuplotTerminal() {
  static const std::string terminal = [] {
    CHER_THROW_UNLESS(FindProgram("gnuplot").has_value(),
                      "gnuplot is not installed (Debian: apt-get install gnuplot-nox)");
    const ProgramResult probe = RunProgram({{"gnuplot", "-e", "set terminal pngcairo"}, "", ""});
    return std::string(probe.ok() ? "pngcairo" : "png");
  }();
  return terminal;
}

std::string GnuplotQuoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "''";
    } else if (c == '\n' || c == '\r') {
      out += ' ';  // a single-quoted string ends at its line
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string GnuplotFile(const fs::path& from, const fs::path& file) {
  std::error_code ec;
  const fs::path dir = fs::absolute(from, ec).lexically_normal();
  const fs::path target = fs::absolute(file, ec).lexically_normal();
  fs::path named = target.lexically_relative(dir);
  if (named.empty()) named = target;
  const std::string text = named.string();
  // A single-quoted gnuplot string cannot hold a line break, and a double-quoted one runs what
  // stands between backquotes as a shell command: such a name is refused.
  CHER_THROW_UNLESS(text.find_first_of("\n\r") == std::string::npos, "gnuplot cannot read ",
                    file.string(), ": its path from ", from.string(),
                    " holds a line break, which no gnuplot string can carry; rename the folder");
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

void WriteReportFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  CHER_THROW_UNLESS(out.good(), "cannot write ", path.string(), ": ", std::strerror(errno));
}

void RunGnuplot(const fs::path& script, const fs::path& png) {
  // an argument vector, no shell: the script is named from its folder, gnuplot's working
  // directory, so no path a user gave is parsed by anything
  const fs::path dir = script.parent_path().empty() ? fs::path(".") : script.parent_path();
  const std::string log = script.string() + ".log";
  const ProgramResult result =
      RunProgram({{"gnuplot", "./" + script.filename().string()}, dir.string(), log});
  std::error_code ec;
  const bool drawn = fs::exists(png, ec);
  if (!result.ok() || !drawn) {
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    std::string tail = text.str();
    if (tail.size() > 2000) tail = "…" + tail.substr(tail.size() - 2000);
    CHER_THROW_UNLESS(false, "gnuplot failed drawing ", png.string(), " (", result.Describe(),
                      drawn ? "" : ", no picture", "; see ", log, ")",
                      tail.empty() ? std::string() : ":\n" + tail);
  }
  fs::remove(log, ec);
}

std::string ConfigurationLabel(const RunSnapshot& run) {
  std::string label = run.env + " " + run.algo;
  if (run.coop_ratio) {
    label += " ρ=" + Decimal(*run.coop_ratio, 3);
  } else if (run.delta) {
    label += " δ=" + Decimal(*run.delta, 3);
  } else if (run.fixed_lambda && run.algo == "cher") {
    label += " λ=" + Decimal(*run.fixed_lambda, 4);
  }
  // fp32, the default, is every run's but those that chose otherwise
  if (run.precision != "fp32") label += " " + run.precision;
  return label;
}

std::vector<std::array<double, 6>> MeanStdOverRuns(const std::vector<Series>& series, double bin) {
  CHER_THROW_UNLESS(bin > 0, "bin width must be positive, got ", bin);
  // per bin, one value per run (a run's last value in that bin)
  std::map<double, std::vector<double>> bins;
  for (const Series& s : series) {
    std::map<double, double> per_run;
    for (const auto& [x, y] : s) {
      if (std::isfinite(x) && std::isfinite(y)) per_run[std::round(x / bin) * bin] = y;
    }
    for (const auto& [x, y] : per_run) bins[x].push_back(y);
  }
  std::vector<std::array<double, 6>> rows;
  for (const auto& [x, values] : bins) {
    double mean = 0;
    for (double v : values) mean += v;
    mean /= static_cast<double>(values.size());
    double var = 0;
    for (double v : values) var += (v - mean) * (v - mean);
    const double std = values.size() > 1 ? std::sqrt(var / (values.size() - 1)) : 0.0;
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    rows.push_back({x, mean, std, static_cast<double>(values.size()), *lo, *hi});
  }
  return rows;
}

namespace {

// Runs grouped by configuration, groups by environment; runs whose files cannot be read are
// named in `unreadable`, not drawn.
using RunsByEnv = std::map<std::string, std::map<std::string, Group>>;
RunsByEnv GroupRuns(const std::vector<std::string>& run_dirs, bool single,
                    std::vector<RunSnapshot>* runs, std::vector<std::string>* unreadable) {
  RunsByEnv by_env;
  for (const std::string& run_dir : run_dirs) {
    RunSnapshot run;
    try {
      run = ReadRunSnapshot(run_dir);
    } catch (const std::exception& e) {
      unreadable->push_back(run_dir + ": " + e.what());
      continue;
    }
    Group& group = by_env[run.env][ConfigurationLabel(run)];
    group.label = single ? run.run_id : ConfigurationLabel(run);
    group.runs.push_back(run);
    runs->push_back(std::move(run));
  }
  return by_env;
}

// One environment's figures, drawn into `report` and linked from `md`.
class EnvSection {
 public:
  EnvSection(const std::string& env, const std::vector<Group>& groups, bool single,
             const fs::path& report, std::ostringstream& md)
      : env_(env),
        groups_(groups),
        single_(single),
        report_(report),
        data_dir_(report / "data"),
        prefix_(single ? "" : Slug(env) + "_"),
        md_(md) {}

  void Write() {
    md_ << "## " << env_ << "\n\n";
    WriteEvaluation();
    WriteTraining();
    WriteTraces();
  }

 private:
  void Add(const std::string& name, const std::string& title, const std::string& ylabel,
           const std::vector<Curve>& curves, const std::vector<Level>& levels = {},
           YScale scale = YScale::kLinear, const std::string& xlabel = "environment steps") {
    if (curves.empty()) return;
    const fs::path png = report_ / (prefix_ + name + ".png");
    Plot(png, env_ + ": " + title, ylabel, curves, levels, !single_, scale, xlabel);
    md_ << "![" << env_ << " " << title << "](" << png.filename().string() << ")\n\n";
  }

  std::vector<Curve> Curves(const char* file, const char* column, bool points) const {
    return GroupCurves(groups_, data_dir_, file, column, points);
  }

  void WriteEvaluation() {
    Add("eval_success", "evaluation success rate", "success rate",
        Curves("eval.csv", "success_rate", true));
    // one panel per target where there are several (the paper's Ant Maze figures)
    const std::vector<std::vector<double>>& targets = groups_.front().runs.front().eval_targets;
    for (size_t t = 0; targets.size() > 1 && t < targets.size(); ++t) {
      const std::string column = "success_t" + std::to_string(t);
      std::ostringstream title;
      title << "evaluation success at target (" << targets[t][0] << ", " << targets[t][1] << ")";
      Add("eval_" + column, title.str(), "success rate", Curves("eval.csv", column.c_str(), true));
    }
    Add("eval_return", "evaluation return", "average return",
        Curves("eval.csv", "average_return", true));
    // the same two over the learner's wall-clock time: what a step costs each configuration
    // (runs that shared the machine shared its load)
    const std::string wall = "wall-clock time of the learner (s)";
    Add("eval_success_wall", "evaluation success rate over wall-clock time", "success rate",
        WallClockCurves(groups_, data_dir_, "success_rate"), {}, YScale::kLinear, wall);
    Add("eval_return_wall", "evaluation return over wall-clock time", "average return",
        WallClockCurves(groups_, data_dir_, "average_return"), {}, YScale::kLinear, wall);
    // the task's own measures (mean speed and its spread on the traffic tasks, apples and bombs
    // on Gather), from the first run's config; other runs of the env share its task
    for (const auto& [name, value] : groups_.front().runs.front().eval_extras) {
      Add("eval_" + name, "evaluation " + name, name, Curves("eval.csv", name.c_str(), true));
    }
  }

  void WriteTraining() {
    Add("train_return", "training return (mean of last 100 episodes)", "return_mean100",
        Curves("progress.csv", "return_mean100", false));
    YScale lambda_scale = YScale::kLinear;
    const std::vector<Curve> lambdas =
        LambdaCurves(Curves("progress.csv", "lambda", false), &lambda_scale);
    Add("lambda",
        lambda_scale == YScale::kLog ? "λ over time (log axis)" : std::string("λ over time"), "λ",
        lambdas, {}, lambda_scale);
    std::vector<Level> deltas;
    for (const Group& g : groups_) {
      if (g.runs.front().delta) deltas.push_back({*g.runs.front().delta, "δ " + g.label});
    }
    Add("q_worker", "worker value q_worker (Q_w + r_w) and its target δ", "q_worker",
        Curves("progress.csv", "q_worker", false), deltas);
  }

  // per configuration, the trace (cher-actor --trace) of its lowest seed that did not diverge,
  // else of its lowest seed, labelled diverged: the trained policy the tables speak of
  void WriteTraces() {
    std::vector<TracedRun> traced;
    for (const Group& g : groups_) {
      const RunSnapshot* lowest = nullptr;
      const auto before = [](const RunSnapshot& a, const RunSnapshot& b) {
        return a.diverged.empty() != b.diverged.empty() ? a.diverged.empty() : a.seed < b.seed;
      };
      for (const RunSnapshot& run : g.runs) {
        if (HasTrace(run.dir) && (!lowest || before(run, *lowest))) lowest = &run;
      }
      if (lowest) {
        const std::string label =
            single_ ? lowest->run_id : g.label + " s" + std::to_string(lowest->seed);
        traced.push_back({lowest->diverged.empty() ? label : label + ", diverged", lowest->dir});
      }
    }
    if (traced.empty()) return;
    const bool traffic = env_ == "ring" || env_ == "highway";
    const std::string name = traffic ? "space_time" : "goal_trajectories";
    const std::string title = traffic ? "space-time diagram of one evaluation episode"
                                      : "the manager's goals and the agent's path";
    const fs::path png = report_ / (prefix_ + name + ".png");
    DrawTrajectoryFigure(traced, png);
    md_ << "![" << env_ << " " << title << "](" << png.filename().string() << ")\n\n";
  }

  const std::string& env_;
  const std::vector<Group>& groups_;
  const bool single_;
  const fs::path report_, data_dir_;
  const std::string prefix_;
  std::ostringstream& md_;
};

void WriteRunsTable(const std::vector<RunSnapshot>& runs, std::ostringstream& md) {
  md << "## Runs\n\n| run | env | algo | seed | λ | δ | ρ | steps | eval success | eval return | "
        "return_mean100 | wall | state |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const RunSnapshot& r : runs) {
    md << "| " << r.run_id << " | " << r.env << " | " << r.algo << " | " << r.seed << " | "
       << Decimal(r.fixed_lambda, 4) << " | " << Decimal(r.delta) << " | " << Decimal(r.coop_ratio)
       << " | " << Decimal(r.steps, 0) << " | " << Decimal(r.eval_success) << " | "
       << Decimal(r.eval_return) << " | " << Decimal(r.return_mean100) << " | "
       << (r.wall_s ? FormatDuration(*r.wall_s) : "-") << " | "
       << (r.finished ? "finished" : "unfinished") << " |\n";
  }
}

// the runs left out, and settings outside the paper's grids (they run, but the report says so)
void WriteCaveats(const std::vector<RunSnapshot>& runs, const std::vector<std::string>& unreadable,
                  std::ostringstream& md) {
  if (!unreadable.empty()) {
    md << "\n## Runs that could not be read (left out above)\n\n";
    for (const std::string& line : unreadable) md << "* " << line << "\n";
  }
  bool any_note = false;
  for (const RunSnapshot& r : runs) {
    for (const std::string& note : r.notes) {
      if (!any_note) md << "\n## Outside the paper's settings\n\n";
      any_note = true;
      md << "* " << r.run_id << ": " << note << "\n";
    }
  }
}

}  // namespace

namespace {

// `dirs` is not empty (WriteReport)
std::string WriteReportOf(const std::vector<std::string>& dirs, const fs::path& report) {
  std::vector<std::string> run_dirs;
  std::map<std::string, std::string> first_dir_of;  // a run's folder name: the first to hold it
  for (const std::string& dir : dirs) {
    const std::vector<std::string> found = FindRunDirs(dir);
    CHER_THROW_UNLESS(!found.empty(), "'", dir, "' holds no run (no config.toml in it or its ",
                      "subdirectories)");
    for (const std::string& run : found) {
      const std::string name = fs::path(run).lexically_normal().filename().string();
      const auto [it, added] = first_dir_of.emplace(name, run);
      CHER_THROW_UNLESS(added, "the run ", name, " is in ", it->second, " and in ", run,
                        ": give each run once");
      run_dirs.push_back(run);
    }
  }
  const bool single = dirs.size() == 1 && IsRunDir(dirs.front());
  std::vector<RunSnapshot> runs;
  std::vector<std::string> unreadable;
  const RunsByEnv by_env = GroupRuns(run_dirs, single, &runs, &unreadable);
  // a run directory that cannot be read is the error itself: nothing is drawn for it
  CHER_THROW_UNLESS(!single || unreadable.empty(), "cannot read the run ", unreadable.front());
  // a folder that cannot be written (a read-only run directory, a file named report) is said
  // once, here, before any figure
  std::error_code ec;
  fs::create_directories(report / "data", ec);
  if (!ec && ::access((report / "data").c_str(), W_OK) != 0) {
    ec.assign(errno, std::generic_category());
  }
  CHER_THROW_UNLESS(!ec, "cannot write the report into ", report.string(), ": ", ec.message());

  std::ostringstream md;
  std::string title;
  for (const std::string& dir : dirs) {
    title += (title.empty() ? "" : " + ") + fs::path(dir).lexically_normal().filename().string();
  }
  md << "# cher report: " << title << "\n\n";
  md << (single ? "One run.\n\n"
                : std::to_string(runs.size()) +
                      " runs; curves are the mean over seeds, bands the minimum to the "
                      "maximum over seeds.\n\n");
  for (const auto& [env, groups_by_label] : by_env) {
    std::vector<Group> groups;
    for (const auto& [label, group] : groups_by_label) groups.push_back(group);
    EnvSection(env, groups, single, report, md).Write();
  }
  WriteRunsTable(runs, md);
  if (!single) {
    std::map<std::string, std::vector<ConfigurationRuns>> tables;
    for (const auto& [env, groups_by_label] : by_env) {
      for (const auto& [label, group] : groups_by_label) {
        ConfigurationRuns config{label, {}};
        for (const RunSnapshot& run : group.runs) config.runs.push_back(&run);
        tables[env].push_back(std::move(config));
      }
    }
    WriteFinalTables(tables, report, md);
    WriteBestPerTarget(tables, md);
    WriteLearnerCost(tables, md);
    WriteAllHumanTables(tables, dirs, md);
  }
  WriteCaveats(runs, unreadable, md);
  const fs::path readme = report / "README.md";
  WriteReportFile(readme, md.str());
  // the report of the others is written; the runs left out make it a failure all the same
  if (!unreadable.empty()) {
    std::string which;
    for (const std::string& line : unreadable) which += "\n  " + line;
    CHER_THROW_UNLESS(false, unreadable.size(), " of ", run_dirs.size(),
                      " runs could not be read; the report in ", readme.string(),
                      " lists them and leaves them out:", which);
  }
  return readme.string();
}

}  // namespace

std::string WriteReport(const std::string& dir) { return WriteReport({dir}, ""); }

std::string WriteReport(const std::vector<std::string>& dirs, const std::string& out) {
  CHER_THROW_UNLESS(!dirs.empty(), "a report needs a run or sweep directory");
  CHER_THROW_UNLESS(dirs.size() == 1 || !out.empty(), "a report of ", dirs.size(),
                    " directories needs --out, the folder to write it into");
  const fs::path report = out.empty() ? fs::path(dirs.front()) / "report" : fs::path(out);
  try {
    return WriteReportOf(dirs, report);
  } catch (const fs::filesystem_error& e) {
    // what the file system refused is an error with its path, never an abort
    CHER_THROW_UNLESS(false, "report of ", dirs.front(), dirs.size() > 1 ? " and the others" : "",
                      ": ", e.what());
  }
  return {};
}

}  // namespace cher::coordinator
