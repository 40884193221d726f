// Tests common/envs/registry.cc: the MuJoCo entries, their defaults and option errors.
#include "common/envs/registry.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher::envs {
namespace {

std::string ErrorOf(const std::string& name, const EnvOptions& options = {}) {
  try {
    MakeEnvironment(name, options);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RegistryTest, ListsTheMujocoTasksSorted) {
  const auto names = EnvironmentNames();
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  for (const char* name :
       {"point-maze", "ant-maze", "ant-four-rooms", "ant-gather", "visual-ant-maze"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  }
}

TEST(RegistryTest, UnknownNameListsTheKnownOnes) {
  const std::string message = ErrorOf("ant-mazee");
  EXPECT_NE(message.find("unknown environment 'ant-mazee'"), std::string::npos) << message;
  for (const auto& name : EnvironmentNames()) {
    EXPECT_NE(message.find(name), std::string::npos) << message;
  }
}

TEST(RegistryTest, PerEnvironmentDefaults) {
  struct Expected {
    const char* name;
    double reward_scale;
    double lambda;
    int horizon;
    int obs_dim;
    int context_dim;
    int goal_dim;
  };
  for (const Expected& e : {Expected{"point-maze", 1.0, 0.005, 50, 4, 2, 2},
                            Expected{"ant-maze", 0.1, 0.005, 500, 30, 2, 15},
                            Expected{"ant-four-rooms", 0.1, 0.005, 500, 30, 2, 15},
                            Expected{"ant-gather", 10.0, 0.01, 500, 30, 20, 15},
                            Expected{"visual-ant-maze", 0.1, 0.005, 500, 30, 2, 15}}) {
    const auto dut = MakeEnvironment(e.name);
    const EnvSpec& spec = dut->spec();
    EXPECT_EQ(spec.name, e.name);
    EXPECT_DOUBLE_EQ(spec.reward_scale, e.reward_scale) << e.name;
    EXPECT_DOUBLE_EQ(spec.default_lambda, e.lambda) << e.name;
    EXPECT_EQ(spec.horizon, e.horizon) << e.name;
    EXPECT_EQ(spec.obs_dim, e.obs_dim) << e.name;
    EXPECT_EQ(spec.context_dim, e.context_dim) << e.name;
    EXPECT_EQ(spec.goal_dim(), e.goal_dim) << e.name;
    EXPECT_EQ(spec.goal_mode, GoalMode::kRelative) << e.name;
  }
}

TEST(RegistryTest, OnlyTheVisualTaskHasAnImage) {
  // the MuJoCo tasks (a SUMO task is one simulation per process, made by its own tests)
  for (const std::string name :
       {"point-maze", "ant-maze", "ant-four-rooms", "ant-gather", "visual-ant-maze"}) {
    const auto dut = MakeEnvironment(name);
    const bool visual = name == "visual-ant-maze";
    EXPECT_EQ(dut->spec().image_bytes(), visual ? 32 * 32 * 3 : 0) << name;
    const std::vector<int> hidden = visual ? std::vector<int>{0, 1} : std::vector<int>{};
    EXPECT_EQ(dut->spec().manager_hidden_obs, hidden) << name;
  }
}

TEST(RegistryTest, OptionsOverrideDefaults) {
  EnvOptions options;
  options.horizon = 123;
  options.reward_scale = 0.5;
  options.params["contact_forces"] = 1.0;
  const auto dut = MakeEnvironment("ant-maze", options);
  EXPECT_EQ(dut->spec().horizon, 123);
  EXPECT_DOUBLE_EQ(dut->spec().reward_scale, 0.5);
  EXPECT_EQ(dut->spec().obs_dim, 30 + 6 * 13);  // the 13 bodies of the ant, not the world
}

TEST(RegistryTest, UnknownOptionNamesTheKeyAndTheKnownOnes) {
  EnvOptions options;
  options.params["contact_force"] = 1.0;
  const std::string message = ErrorOf("ant-gather", options);
  EXPECT_NE(message.find("unknown option 'contact_force'"), std::string::npos) << message;
  EXPECT_NE(message.find("known: contact_forces"), std::string::npos) << message;
  EnvOptions point_options;
  point_options.params["radius"] = 1.0;
  const std::string point_message = ErrorOf("point-maze", point_options);
  EXPECT_NE(point_message.find("'radius'"), std::string::npos) << point_message;
  EXPECT_NE(point_message.find("success_radius"), std::string::npos) << point_message;
}

TEST(RegistryTest, BadOptionValuesAreErrors) {
  EnvOptions horizon;
  horizon.horizon = 0;
  EXPECT_NE(ErrorOf("point-maze", horizon).find("horizon must be positive"), std::string::npos);
  EnvOptions contact;
  contact.params["contact_forces"] = 2.0;
  EXPECT_NE(ErrorOf("ant-maze", contact).find("contact_forces must be 0 or 1"), std::string::npos);
}

}  // namespace
}  // namespace cher::envs
