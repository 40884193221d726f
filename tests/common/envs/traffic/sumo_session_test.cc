// Tests common/envs/traffic/sumo_session.cc (and the traffic entries of the registry).
#include "common/envs/traffic/sumo_session.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "common/envs/registry.h"
#include "common/util/check.h"

namespace cher::envs::traffic::internal {
namespace {

TEST(SumoSessionTest, TempDirIsPrivateAndRemoved) {
  std::string path;
  {
    const TempDir dut("cher-test-");
    path = dut.path();
    ASSERT_TRUE(std::filesystem::is_directory(path));
    const auto perms = std::filesystem::status(path).permissions();
    EXPECT_EQ(perms & std::filesystem::perms::others_all, std::filesystem::perms::none);
    std::ofstream(path + "/file.txt") << "x";
    const TempDir other("cher-test-");
    EXPECT_NE(other.path(), path);
  }
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(SumoSessionTest, FailingToolReportsItsLog) {
  const TempDir dir("cher-test-");
  const std::string netconvert = FindSumoTool("netconvert");
  try {
    RunTool({netconvert, "--node-files", dir.path() + "/missing.nod.xml"}, dir.path() + "/log");
    FAIL() << "netconvert succeeded on a missing file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.nod.xml"), std::string::npos) << e.what();
  }
}

TEST(SumoSessionTest, BadArgumentsAreAClearError) {
  SumoSession dut;
  EXPECT_THROW(dut.Load({"--net-file", "/nonexistent/net.xml"}), Error);
  EXPECT_FALSE(dut.owns());
}

TEST(SumoSessionTest, RegistryBuildsBothTasks) {
  const auto names = EnvironmentNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "ring"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "highway"), names.end());
  EnvOptions options;
  options.params["warmup_steps"] = 0;
  EXPECT_EQ(MakeEnvironment("ring", options)->spec().obs_dim, 25);
  EXPECT_EQ(MakeEnvironment("highway", options)->spec().obs_dim, 250);  // 10 slots × 5 frames × 5
}

}  // namespace
}  // namespace cher::envs::traffic::internal
