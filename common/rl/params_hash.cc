#include "common/rl/params_hash.h"

#include <cstdio>

namespace cher::rl {
namespace {

constexpr uint64_t kFnvOffset = 1469598103934665603ULL;
constexpr uint64_t kFnvPrime = 1099511628211ULL;

uint64_t Fnv(const void* data, size_t bytes, uint64_t hash = kFnvOffset) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < bytes; ++i) hash = (hash ^ p[i]) * kFnvPrime;
  return hash;
}

void AddTd3(const std::string& prefix, Td3& td3, ParamsHash* out) {
  const std::pair<const char*, const nn::Mlp*> nets[] = {{"actor", &td3.actor()},
                                                         {"critic1", &td3.critic1()},
                                                         {"critic2", &td3.critic2()},
                                                         {"actor_target", &td3.actor_target()},
                                                         {"critic1_target", &td3.critic1_target()},
                                                         {"critic2_target", &td3.critic2_target()}};
  for (const auto& [name, net] : nets) {
    const auto& params = net->params();
    out->nets.emplace_back(
        prefix + name, Fnv(params.data(), sizeof(params[0]) * static_cast<size_t>(params.size())));
    out->num_params += static_cast<int64_t>(params.size());
  }
}

}  // namespace

ParamsHash HashParams(LearnerCore& core) {
  ParamsHash out;
  AddTd3("worker_", core.worker(), &out);
  if (Td3* manager = core.manager()) AddTd3("manager_", *manager, &out);
  const double lambda = core.lambda();
  out.nets.emplace_back("lambda", Fnv(&lambda, sizeof lambda));
  uint64_t all = kFnvOffset;
  for (const auto& [name, hash] : out.nets) all = Fnv(&hash, sizeof hash, all);
  out.all = all;
  return out;
}

std::string ToText(const ParamsHash& hash) {
  char line[128];
  std::snprintf(line, sizeof line, "params %016llx (%lld values)\n",
                static_cast<unsigned long long>(hash.all), static_cast<long long>(hash.num_params));
  std::string text = line;
  for (const auto& [name, value] : hash.nets) {
    std::snprintf(line, sizeof line, "  %-24s %016llx\n", name.c_str(),
                  static_cast<unsigned long long>(value));
    text += line;
  }
  return text;
}

}  // namespace cher::rl
