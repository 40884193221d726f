// Tests common/envs/mujoco/model_xml.cc: the compiled ant against facts computed by hand from the
// reference geometry of h-baselines' hbaselines/envs/efficient_hrl/assets/ant.xml (the body tree
// of HIRO's and rllab's ant): torso sphere r 0.25; per leg a fixed hip capsule (torso centre to
// (±0.2, ±0.2)), a hinged thigh of the same length and a foot twice as long, all r 0.08;
// density 5. docs/FIDELITY.md lists the sources.
#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "common/envs/mujoco/ant_env.h"
#include "common/envs/mujoco/maze_layout.h"
#include "common/envs/mujoco/model_xml.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "tests/common/envs/mujoco/authors_four_rooms.h"

namespace cher::envs {
namespace {

constexpr double kDensity = 5.0;
constexpr double kLegRadius = 0.08;

double CapsuleMass(double length) {
  const double r = kLegRadius;
  return kDensity * (std::numbers::pi * r * r * length + 4.0 / 3.0 * std::numbers::pi * r * r * r);
}

double Radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

class AntModelTest : public ::testing::Test {
 protected:
  AntModelTest() : sim_(AntXml({}, 1.0), "ant") {}

  int Id(mjtObj type, const std::string& name) const {
    const int id = mj_name2id(sim_.model(), type, name.c_str());
    EXPECT_GE(id, 0) << name;
    return id;
  }

  internal::MujocoSim sim_;
};

TEST_F(AntModelTest, BodyTreeAndMassesMatchTheReferenceAnt) {
  const mjModel* m = sim_.model();
  // world, torso, and per leg the welded hip body, the thigh and the foot
  EXPECT_EQ(m->nbody, 14);
  EXPECT_EQ(m->nq, 15);
  EXPECT_EQ(m->nv, 14);
  const double torso = kDensity * 4.0 / 3.0 * std::numbers::pi * std::pow(0.25, 3);
  const double hip = CapsuleMass(0.2 * std::sqrt(2.0));
  const double foot = CapsuleMass(0.4 * std::sqrt(2.0));
  EXPECT_NEAR(torso, 0.32724923, 1e-7);  // the figures as computed from the reference file
  EXPECT_NEAR(hip, 0.03915775, 1e-7);
  EXPECT_NEAR(foot, 0.06759220, 1e-7);
  EXPECT_NEAR(m->body_mass[Id(mjOBJ_BODY, "torso")], torso, 1e-6);
  double total = 0.0;
  for (int b = 0; b < m->nbody; ++b) total += m->body_mass[b];
  EXPECT_NEAR(total, 0.91088008, 1e-6);
  for (int leg = 1; leg <= 4; ++leg) {
    const std::string k = std::to_string(leg);
    const int fixed_hip = Id(mjOBJ_BODY, "leg_" + k);
    EXPECT_NEAR(m->body_mass[fixed_hip], hip, 1e-6) << "leg " << leg;
    EXPECT_NEAR(m->body_mass[Id(mjOBJ_BODY, "thigh_" + k)], hip, 1e-6) << "leg " << leg;
    EXPECT_NEAR(m->body_mass[Id(mjOBJ_BODY, "shin_" + k)], foot, 1e-6) << "leg " << leg;
    // the hip capsule's body has no joint: it is welded to the torso
    EXPECT_EQ(m->body_jntnum[fixed_hip], 0) << "leg " << leg;
    EXPECT_EQ(m->body_parentid[fixed_hip], Id(mjOBJ_BODY, "torso"));
  }
}

TEST_F(AntModelTest, JointsAndActuatorsMatchTheReferenceAnt) {
  const mjModel* m = sim_.model();
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.02);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  // ankles bend down: 30°..70° on legs 1 and 4, −70°..−30° on legs 2 and 3
  const double ankle_lo[] = {30, -70, -70, 30};
  for (int leg = 1; leg <= 4; ++leg) {
    const std::string k = std::to_string(leg);
    const int hip = Id(mjOBJ_JOINT, "hip_" + k);
    const int ankle = Id(mjOBJ_JOINT, "ankle_" + k);
    EXPECT_NEAR(m->jnt_range[2 * hip], Radians(-30), 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * hip + 1], Radians(30), 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * ankle], Radians(ankle_lo[leg - 1]), 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * ankle + 1], Radians(ankle_lo[leg - 1] + 40), 1e-9);
    EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[hip]], 1.0);
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[ankle]], 1.0);
  }
  // eight motors, gear 1, ±30, in the reference's order: leg 4, then legs 1, 2, 3
  ASSERT_EQ(m->nu, 8);
  const int order[] = {4, 1, 2, 3};
  for (int a = 0; a < m->nu; ++a) {
    const std::string joint =
        std::string(a % 2 == 0 ? "hip_" : "ankle_") + std::to_string(order[a / 2]);
    EXPECT_EQ(m->actuator_trnid[2 * a], Id(mjOBJ_JOINT, joint)) << "actuator " << a;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * a], 1.0);
    EXPECT_TRUE(m->actuator_ctrllimited[a]);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a], -30.0);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a + 1], 30.0);
  }
  // the torso starts 0.75 above the floor
  EXPECT_DOUBLE_EQ(m->qpos0[2], 0.75);
}

TEST(AntTaskModelTest, FourRoomsWallsStandOnExactlyTheAuthorsWallCells) {
  // the authors' grid (authors_four_rooms.h), block 2, walls 1 tall
  const internal::MujocoSim sim(AntTaskXml(AntTask::kFourRooms), "ant-four-rooms");
  const mjModel* m = sim.model();
  // a cell centre is inside a wall geom of the compiled model exactly when the grid says wall
  const auto inside_wall = [m](double x, double y) {
    for (int g = 0; g < m->ngeom; ++g) {
      if (m->geom_type[g] != mjGEOM_BOX || m->geom_bodyid[g] != 0) continue;
      const double* pos = m->geom_pos + 3 * g;
      const double* size = m->geom_size + 3 * g;
      EXPECT_DOUBLE_EQ(size[2], 0.5);
      if (std::abs(x - pos[0]) < size[0] && std::abs(y - pos[1]) < size[1]) return true;
    }
    return false;
  };
  for (int i = 0; i < 13; ++i) {
    for (int j = 0; j < 13; ++j) {
      const bool wall = authors::kFourRooms[i][j] == 1;
      // row i at y = 2(i − 1), column j at x = 2(j − 1): the start cell (1, 1) is the origin
      EXPECT_EQ(inside_wall(2.0 * (j - 1), 2.0 * (i - 1)), wall) << "cell " << i << ", " << j;
    }
  }
}

}  // namespace
}  // namespace cher::envs
