// Tests common/envs/mujoco/mujoco_sim.cc: MuJoCo errors and warnings caught, never a crash.
#include "common/envs/mujoco/mujoco_sim.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "common/envs/mujoco/model_xml.h"
#include "common/util/check.h"

namespace cher::envs::internal {
namespace {

void RaiseMujocoError(void*) { mju_error("deliberate test error"); }

TEST(MujocoSimTest, ErrorsReturnToTheCallerWithTheirText) {
  std::string message;
  EXPECT_FALSE(CallCatchingMujocoErrors(&RaiseMujocoError, nullptr, &message));
  EXPECT_NE(message.find("deliberate test error"), std::string::npos) << message;
  // a guard that sees no error says so
  EXPECT_TRUE(CallCatchingMujocoErrors([](void*) {}, nullptr, &message));
}

TEST(MujocoSimTest, BadXmlThrowsMujocoText) {
  try {
    MujocoSim dut("<mujoco><worldbody><geom type=\"blob\"/></worldbody></mujoco>", "bad-model");
    FAIL() << "a bad model loaded";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("bad-model"), std::string::npos) << message;
    EXPECT_NE(message.find("blob"), std::string::npos) << message;
  }
}

TEST(MujocoSimTest, BadVelocityIsReportedAsASimulatorReset) {
  MujocoSim dut(AntXml({}, 1.0), "ant");
  ASSERT_EQ(dut.Step(5, false), nullptr);
  dut.data()->qvel[0] = std::numeric_limits<double>::quiet_NaN();
  const char* fault = dut.Step(5, false);
  ASSERT_NE(fault, nullptr);
  EXPECT_STREQ(fault, "simulator_reset");
  // the state is sound again and stepping goes on
  for (int i = 0; i < dut.model()->nv; ++i) EXPECT_TRUE(std::isfinite(dut.data()->qvel[i]));
  EXPECT_EQ(dut.Step(5, false), nullptr);
}

TEST(MujocoSimTest, RuntimeMujocoErrorIsASimulatorError) {
  // a stack big enough to compile the ant (900 is not) but too small to step it: mj_step raises
  // mju_error, which would otherwise exit the process
  std::string xml = AntXml({}, 1.0);
  xml.insert(xml.find("<default>"), "<size nstack=\"1000\"/>\n");
  MujocoSim dut(xml, "ant-small-stack");
  const char* fault = dut.Step(20, false);
  ASSERT_NE(fault, nullptr);
  EXPECT_STREQ(fault, "simulator_error");
  EXPECT_NE(dut.last_message().find("Stack overflow"), std::string::npos) << dut.last_message();
  // the data was reset and is usable: the same overflow is caught again, not a crash
  EXPECT_STREQ(dut.Step(20, false), "simulator_error");
}

}  // namespace
}  // namespace cher::envs::internal
