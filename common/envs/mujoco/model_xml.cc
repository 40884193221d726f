#include "common/envs/mujoco/model_xml.h"

#include <sstream>

namespace cher::envs {
namespace {

// Walls belong to the world body: they collide with the robot (its contype 1) but not each other.
void WriteWalls(std::ostringstream& xml, const std::vector<WallBox>& walls, double half_height) {
  for (size_t i = 0; i < walls.size(); ++i) {
    const WallBox& w = walls[i];
    xml << "    <geom name=\"wall_" << i << "\" type=\"box\" contype=\"0\" conaffinity=\"1\" pos=\""
        << w.x << ' ' << w.y << ' ' << half_height << "\" size=\"" << w.half_x << ' ' << w.half_y
        << ' ' << half_height << "\" rgba=\"" << w.rgba[0] << ' ' << w.rgba[1] << ' ' << w.rgba[2]
        << ' ' << w.rgba[3] << "\"/>\n";
  }
}

// One leg as in h-baselines' assets/ant.xml: a body welded to the torso holding the fixed hip
// capsule (aux_<k>_geom, torso centre → hip), then the hip hinge (about z) with the thigh, then
// the ankle hinge about the horizontal axis across the leg with the foot.
void WriteLeg(std::ostringstream& xml, int index, double dx, double dy, double ankle_lo,
              double ankle_hi) {
  // about (−dy, dx, 0) a positive angle turns the leg down; a leg whose range is negative gets
  // the opposite axis, so that every leg bends down inside its range
  const double sign = ankle_lo > 0.0 ? 1.0 : -1.0;
  xml << "      <body name=\"leg_" << index << "\" pos=\"0 0 0\">\n"
      << "        <geom name=\"aux_geom_" << index << "\" type=\"capsule\" fromto=\"0 0 0 "
      << 0.2 * dx << ' ' << 0.2 * dy << " 0\" size=\"0.08\"/>\n"
      << "        <body name=\"thigh_" << index << "\" pos=\"" << 0.2 * dx << ' ' << 0.2 * dy
      << " 0\">\n"
      << "          <joint name=\"hip_" << index
      << "\" type=\"hinge\" axis=\"0 0 1\" range=\"-30 30\"/>\n"
      << "          <geom name=\"thigh_geom_" << index << "\" type=\"capsule\" fromto=\"0 0 0 "
      << 0.2 * dx << ' ' << 0.2 * dy << " 0\" size=\"0.08\"/>\n"
      << "          <body name=\"shin_" << index << "\" pos=\"" << 0.2 * dx << ' ' << 0.2 * dy
      << " 0\">\n"
      << "            <joint name=\"ankle_" << index << "\" type=\"hinge\" axis=\"" << -sign * dy
      << ' ' << sign * dx << " 0\" range=\"" << ankle_lo << ' ' << ankle_hi << "\"/>\n"
      << "            <geom name=\"shin_geom_" << index << "\" type=\"capsule\" fromto=\"0 0 0 "
      << 0.4 * dx << ' ' << 0.4 * dy << " 0\" size=\"0.08\"/>\n"
      << "          </body>\n"
      << "        </body>\n"
      << "      </body>\n";
}

}  // namespace

std::string AntXml(const std::vector<WallBox>& walls, double wall_half_height) {
  std::ostringstream xml;
  xml << "<mujoco model=\"ant\">\n"
      << "  <compiler angle=\"degree\" inertiafromgeom=\"true\"/>\n"
      << "  <option timestep=\"0.02\" integrator=\"RK4\"/>\n"
      << "  <default>\n"
      << "    <joint limited=\"true\" armature=\"1\" damping=\"1\"/>\n"
      << "    <geom condim=\"3\" contype=\"1\" conaffinity=\"0\" density=\"5\" "
         "friction=\"1 0.5 0.5\" margin=\"0.01\" rgba=\"0.8 0.6 0.4 1\"/>\n"
      << "    <motor ctrllimited=\"true\" ctrlrange=\"-30 30\" gear=\"1\"/>\n"
      << "  </default>\n"
      << "  <worldbody>\n"
      << "    <geom name=\"floor\" type=\"plane\" size=\"40 40 0.1\" contype=\"0\" "
         "conaffinity=\"1\" rgba=\"0.8 0.9 0.8 1\"/>\n";
  WriteWalls(xml, walls, wall_half_height);
  xml << "    <body name=\"torso\" pos=\"0 0 0.75\">\n"
      << "      <joint name=\"root\" type=\"free\" limited=\"false\" armature=\"0\" "
         "damping=\"0\"/>\n"
      << "      <geom name=\"torso_geom\" type=\"sphere\" size=\"0.25\"/>\n";
  WriteLeg(xml, 1, 1.0, 1.0, 30.0, 70.0);
  WriteLeg(xml, 2, -1.0, 1.0, -70.0, -30.0);
  WriteLeg(xml, 3, -1.0, -1.0, -70.0, -30.0);
  WriteLeg(xml, 4, 1.0, -1.0, 30.0, 70.0);
  xml << "    </body>\n"
      << "  </worldbody>\n"
      << "  <actuator>\n";
  // h-baselines' actuator order: leg 4 first, then legs 1, 2, 3
  for (int i : {4, 1, 2, 3}) {
    xml << "    <motor joint=\"hip_" << i << "\"/>\n"
        << "    <motor joint=\"ankle_" << i << "\"/>\n";
  }
  xml << "  </actuator>\n"
      << "</mujoco>\n";
  return xml.str();
}

std::string PointXml(const std::vector<WallBox>& walls, double radius, double max_speed,
                     double timestep_s) {
  std::ostringstream xml;
  // velocity servo gain: kv·dt/m = 1 reaches the commanded velocity in one explicit Euler step
  const double mass = 1.0;
  const double kv = mass / timestep_s;
  xml << "<mujoco model=\"point\">\n"
      << "  <option timestep=\"" << timestep_s << "\" integrator=\"Euler\" gravity=\"0 0 0\"/>\n"
      << "  <worldbody>\n";
  WriteWalls(xml, walls, 0.5);
  xml << "    <body name=\"point\" pos=\"0 0 0.5\">\n"
      << "      <joint name=\"x\" type=\"slide\" axis=\"1 0 0\" limited=\"false\"/>\n"
      << "      <joint name=\"y\" type=\"slide\" axis=\"0 1 0\" limited=\"false\"/>\n"
      << "      <geom name=\"point_geom\" type=\"sphere\" size=\"" << radius << "\" mass=\"" << mass
      << "\" contype=\"1\" conaffinity=\"0\" condim=\"1\" rgba=\"0.9 0.3 0.2 1\"/>\n"
      << "    </body>\n"
      << "  </worldbody>\n"
      << "  <actuator>\n"
      << "    <velocity joint=\"x\" kv=\"" << kv << "\" ctrllimited=\"true\" ctrlrange=\""
      << -max_speed << ' ' << max_speed << "\"/>\n"
      << "    <velocity joint=\"y\" kv=\"" << kv << "\" ctrllimited=\"true\" ctrlrange=\""
      << -max_speed << ' ' << max_speed << "\"/>\n"
      << "  </actuator>\n"
      << "</mujoco>\n";
  return xml.str();
}

}  // namespace cher::envs
