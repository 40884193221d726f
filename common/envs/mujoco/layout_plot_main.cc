// cher-env-plot: writes a gnuplot script that draws an environment's layout from its compiled
// MuJoCo model (every static box is a wall), with the start, the targets and, for Gather, one
// episode's apples and bombs. Usage: cher-env-plot NAME OUT.png | gnuplot
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "common/envs/mujoco/ant_env.h"
#include "common/envs/registry.h"

namespace {

int Plot(const std::string& name, const std::string& out_png) {
  using namespace cher::envs;
  const auto env = MakeEnvironment(name);
  auto& mujoco_env = dynamic_cast<MujocoEnvironment&>(*env);
  std::printf("set terminal pngcairo size 640,640 font 'sans,11'\n");
  std::printf("set output '%s'\n", out_png.c_str());
  std::printf("set size ratio -1\nset grid\nset key outside bottom center horizontal\n");
  std::printf("set title '%s (walls from the compiled model)'\n", name.c_str());
  double lo = 1e9, hi = -1e9;
  int object = 1;
  for (const WallBox& w : mujoco_env.WallBoxes()) {
    const double x0 = w.x - w.half_x, y0 = w.y - w.half_y, x1 = w.x + w.half_x, y1 = w.y + w.half_y;
    std::printf("set object %d rect from %g,%g to %g,%g fc rgb '#555566' fs solid noborder\n",
                object++, x0, y0, x1, y1);
    lo = std::min({lo, x0, y0});
    hi = std::max({hi, x1, y1});
  }
  std::printf("set xrange [%g:%g]\nset yrange [%g:%g]\n", lo - 1, hi + 1, lo - 1, hi + 1);

  Observation obs = Observation::For(env->spec());
  env->Reset(1, &obs);
  std::string plot = "plot '-' with points pt 7 ps 2 lc rgb '#1f77b4' title 'start (0,0)'";
  std::string data = "0 0\ne\n";
  if (!env->spec().eval_targets.empty()) {
    plot += ", '-' with points pt 3 ps 3 lw 2 lc rgb '#d62728' title 'evaluation targets'";
    for (const auto& t : env->spec().eval_targets)
      data += std::to_string(t[0]) + " " + std::to_string(t[1]) + "\n";
    data += "e\n";
  }
  if (const auto* ant = dynamic_cast<const AntEnv*>(env.get()); ant && !ant->objects().empty()) {
    std::string apples, bombs;
    for (const auto& o : ant->objects()) {
      (o.apple ? apples : bombs) += std::to_string(o.x) + " " + std::to_string(o.y) + "\n";
    }
    plot += ", '-' with points pt 7 ps 2 lc rgb '#2ca02c' title 'apples (+1)'";
    plot += ", '-' with points pt 7 ps 2 lc rgb '#d62728' title 'bombs (-1)'";
    plot += ", '-' with lines dt 2 lc rgb '#1f77b4' title 'sensor range 6'";
    data += apples + "e\n" + bombs + "e\n";
    for (int k = 0; k <= 72; ++k) {
      const double a = 2.0 * 3.14159265358979 * k / 72;
      data += std::to_string(6.0 * std::cos(a)) + " " + std::to_string(6.0 * std::sin(a)) + "\n";
    }
    data += "e\n";
  }
  std::printf("%s\n%s", plot.c_str(), data.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: cher-env-plot NAME OUT.png | gnuplot\n");
    return 2;
  }
  try {
    return Plot(argv[1], argv[2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-env-plot: %s\n", e.what());
    return 2;
  }
}
