#include "coordinator/trajectory_figures.h"

#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/util/check.h"
#include "coordinator/display.h"
#include "coordinator/report.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
namespace {

nlohmann::json ReadTrace(const TracedRun& run) {
  const fs::path path = fs::path(run.dir) / "trajectories" / "trace.json";
  std::ifstream in(path);
  CHER_THROW_UNLESS(in.good(), "cannot read ", path.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    CHER_THROW_UNLESS(false, path.string(), " is not valid JSON: ", e.what());
  }
  return {};
}

// a trace file named from `from`, gnuplot's working directory (the figure's folder)
std::string File(const TracedRun& run, const std::string& name, const fs::path& from) {
  const fs::path path = fs::path(run.dir) / "trajectories" / name;
  std::error_code ec;
  CHER_THROW_UNLESS(fs::exists(path, ec), "trace file ", path.string(), " is missing");
  return GnuplotFile(from, path);
}

double Info(const nlohmann::json& episode, const char* name) {
  const auto& info = episode.value("info", nlohmann::json::object());
  return info.contains(name) ? info[name].get<double>() : NAN;
}

// the kinds of rows layout.csv holds (wall, target, apple, bomb)
std::set<std::string> LayoutKinds(const TracedRun& run) {
  std::ifstream in(fs::path(run.dir) / "trajectories" / "layout.csv");
  std::set<std::string> kinds;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) kinds.insert(line.substr(0, line.find(',')));
  return kinds;
}

// the path (lines) and the manager's goals at period starts (circles), per traced episode,
// over the walls, targets and Gather's objects
void MazePanel(const TracedRun& run, const nlohmann::json& trace, const fs::path& from,
               std::ostream& gp) {
  const std::string layout = File(run, "layout.csv", from);
  gp << "set title "
     << GnuplotQuoted(run.label + " (policy of step " + std::to_string(trace.value("steps", 0)) +
                      ")")
     << " noenhanced\n";
  // walls, then whichever of Gather's objects and the evaluation targets the layout has
  std::string plot = "plot " + layout +
                     " skip 1 using ((strcol(1) eq 'wall') ? ($2+$4)/2 : 1/0):(($3+$5)/2):"
                     "(($4-$2)/2):(($5-$3)/2) with boxxyerror fs solid 1.0 fc rgb '#555566' "
                     "notitle";
  const std::set<std::string> kinds = LayoutKinds(run);
  const std::vector<std::pair<std::string, std::string>> marks = {
      {"apple", "pt 7 ps 1.5 lc rgb '#2ca02c'"},
      {"bomb", "pt 7 ps 1.5 lc rgb '#d62728'"},
      {"target", "pt 3 ps 3 lw 2 lc rgb '#d62728'"}};
  for (const auto& [kind, style] : marks) {
    if (!kinds.count(kind)) continue;
    plot += ", " + layout + " skip 1 using ((strcol(1) eq '" + kind +
            "') ? $2 : 1/0):3 with points " + style + " title '" + kind + "'";
  }
  int color = 1;
  for (const auto& episode : trace["episodes"]) {
    const std::string file = File(run, episode["file"].get<std::string>(), from);
    const int target = episode.value("target", -1);
    const std::string name = target >= 0 ? "target " + std::to_string(target) : "episode";
    const std::string lc = " lc " + std::to_string(color++);
    std::string about = "return " + Decimal(episode.value("return", 0.0), 1);
    if (episode.contains("goal_miss_mean")) {
      about += ", goals missed by " + Decimal(episode["goal_miss_mean"].get<double>(), 2);
    }
    plot += ", " + file + " skip 1 using 2:3 with lines lw 2" + lc + " title " +
            GnuplotQuoted(name + ": path (" + about + ")");
    if (trace.value("algo", "") != "td3") {
      plot += ", " + file + " skip 1 using (($6 > 0) ? $4 : 1/0):5 with points pt 6 ps 1" + lc +
              " title " + GnuplotQuoted(name + ": manager goals");
    }
  }
  gp << plot << "\n";
}

// positions against time coloured by speed; the policy's vehicles in black
void SpaceTimePanel(const std::string& title, const std::string& file, bool draw_controlled,
                    const std::string& controlled, std::ostream& gp) {
  gp << "set title " << GnuplotQuoted(title) << " noenhanced\n"
     << "stats " << file << " skip 1 using 1 nooutput\n"
     << "t0 = STATS_min\n";
  std::string plot =
      "plot " + file + " skip 1 using ($1 - t0):3:4 with points pt 7 ps 0.35 palette notitle";
  if (draw_controlled) {
    plot += ", " + file +
            " skip 1 using (($5 > 0) ? $1 - t0 : 1/0):3 with points pt 7 ps 0.35 lc rgb 'black' "
            "title '" +
            controlled + "'";
  }
  gp << plot << "\n";
}

std::string SpeedsOf(const nlohmann::json& episode) {
  return "mean speed " + Decimal(Info(episode, "episode_speed_mean_mps"), 2) + " m/s, spread " +
         Decimal(Info(episode, "episode_speed_std_mps"), 2);
}

}  // namespace

bool HasTrace(const std::string& run_dir) {
  return fs::exists(fs::path(run_dir) / "trajectories" / "trace.json");
}

void DrawTrajectoryFigure(const std::vector<TracedRun>& runs, const fs::path& png) {
  CHER_DEMAND(!runs.empty());
  std::vector<nlohmann::json> traces;
  for (const TracedRun& run : runs) traces.push_back(ReadTrace(run));
  const std::string env = traces.front().value("env", "");
  const bool ring = env == "ring";
  // the traffic tasks: space-time diagrams, the all-human one first
  const bool traffic = ring || env == "highway";
  const int panels = static_cast<int>(runs.size()) + (traffic ? 1 : 0);
  const fs::path script = fs::path(png).replace_extension(".gp");
  const fs::path from = script.parent_path();  // gnuplot's working directory (RunGnuplot)
  {
    std::ostringstream gp;
    // a highway episode is long (1800 s): its panels are wider, for the time axis
    gp << "set terminal " << GnuplotTerminal() << " size "
       << (ring || !traffic ? 560 : 720) * panels << "," << (traffic ? 480 : 620) << "\n"
       << "set output " << GnuplotFile(from, png) << "\n"
       << "set datafile separator ','\nset grid\nset key below noenhanced\n"
       << "set multiplot layout 1," << panels << "\n";
    if (traffic) {
      gp << "set xlabel 'time in the episode (s)'\n";
      if (ring) {
        gp << "set ylabel 'position on the ring (m)'\n"
           << "set cblabel 'speed (m/s)'\nset cbrange [0:10]\n";
      } else {
        // the open road from its entry: the fast stretch, then the slow one that seeds the waves
        const nlohmann::json road = traces.front().value("road", nlohmann::json::object());
        const double length = road.value("length_m", 2800.0);
        const double slow_from = road.value("slow_from_m", 2500.0);
        const double top = road.value("speed_limit_mps", 30.0);
        gp << "set ylabel 'position along the highway (m)'\nset yrange [0:" << Decimal(length, 0)
           << "]\n"
           << "set arrow 1 from graph 0, first " << Decimal(slow_from, 0) << " to graph 1, first "
           << Decimal(slow_from, 0) << " nohead dt 2 lw 1.5 lc rgb '#333333' front\n"
           << "set style textbox opaque noborder\n"
           << "set label 1 'slow stretch (" << Decimal(road.value("slow_speed_mps", 6.0), 0)
           << " m/s)' at graph 0.02, first " << Decimal(slow_from + 0.4 * (length - slow_from), 0)
           << " front boxed\n"
           << "set cblabel 'speed (m/s)'\nset cbrange [0:" << Decimal(top, 0) << "]\n";
      }
      gp << "set palette defined (0 '#b2182b', 3 '#ef8a62', 6 '#fddbc7', 8 '#67a9cf', "
            "10 '#2166ac')\n";
      const nlohmann::json* human = nullptr;
      for (const auto& e : traces.front()["episodes"]) {
        if (e.value("all_human", false)) human = &e;
      }
      CHER_THROW_UNLESS(human != nullptr, runs.front().dir, "/trajectories/trace.json has no ",
                        "all-human episode");
      const std::string controlled = ring ? "controlled vehicle" : "controlled vehicles";
      SpaceTimePanel("all human, same episode (" + SpeedsOf(*human) + ")",
                     File(runs.front(), "final-space-time-human.csv", from), false, controlled, gp);
      for (size_t i = 0; i < runs.size(); ++i) {
        for (const auto& e : traces[i]["episodes"]) {
          if (e.value("all_human", false)) continue;
          SpaceTimePanel(runs[i].label + " (step " + std::to_string(traces[i].value("steps", 0)) +
                             "; " + SpeedsOf(e) + ")",
                         File(runs[i], e["file"].get<std::string>(), from), true, controlled, gp);
        }
      }
    } else {
      gp << "set size ratio -1\nset xlabel 'x'\nset ylabel 'y'\n";
      for (size_t i = 0; i < runs.size(); ++i) MazePanel(runs[i], traces[i], from, gp);
    }
    gp << "unset multiplot\n";
    WriteReportFile(script, gp.str());
  }
  RunGnuplot(script, png);
}

}  // namespace cher::coordinator
