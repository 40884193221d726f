#include "common/envs/registry.h"

#include <algorithm>
#include <functional>
#include <map>

#include "common/envs/mujoco/mujoco_envs.h"
#include "common/envs/traffic/highway_env.h"
#include "common/envs/traffic/ring_road_env.h"
#include "common/util/check.h"

namespace cher::envs {
namespace {

using Factory = std::function<std::unique_ptr<Environment>(const EnvOptions&)>;

// Each task family adds its entries here.
const std::map<std::string, Factory>& Factories() {
  static const std::map<std::string, Factory> factories = {
      {"ant-four-rooms", &MakeAntFourRooms},
      {"ant-gather", &MakeAntGather},
      {"ant-maze", &MakeAntMaze},
      {"point-maze", &MakePointMaze},
      {"visual-ant-maze", &MakeVisualAntMaze},
      {"highway", [](const EnvOptions& o) { return std::make_unique<traffic::HighwayEnv>(o); }},
      {"ring", [](const EnvOptions& o) { return std::make_unique<traffic::RingRoadEnv>(o); }},
  };
  return factories;
}

}  // namespace

std::vector<std::string> EnvironmentNames() {
  std::vector<std::string> names;
  for (const auto& [name, factory] : Factories()) names.push_back(name);
  return names;
}

std::unique_ptr<Environment> MakeEnvironment(const std::string& name, const EnvOptions& options) {
  const auto& factories = Factories();
  const auto it = factories.find(name);
  if (it == factories.end()) {
    std::string known;
    for (const auto& [known_name, factory] : factories) {
      known += known.empty() ? known_name : ", " + known_name;
    }
    CHER_THROW_UNLESS(false, "unknown environment '", name, "'; known: ", known);
  }
  return it->second(options);
}

}  // namespace cher::envs
