#include "common/rl/policy_file.h"

#include <sstream>
#include <vector>

#include "common/rl/config.h"
#include "common/rl/learner_core.h"
#include "common/util/binary_io.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"

namespace cher::rl {
namespace {

constexpr const char* kIdentity = "policy-identity";
constexpr const char* kConfig = "config";
constexpr const char* kActing = "acting";
constexpr const char* kWorker = "worker";

std::string IdentityText(const PolicyFile& p) {
  std::ostringstream out;
  out << "run_id " << p.run_id << "\nenv " << p.env << "\nalgo " << p.algo << "\nsteps " << p.steps
      << "\nidentity_hash " << p.identity_hash << "\n";
  return out.str();
}

void ParseIdentity(std::string_view text, const std::string& path, PolicyFile* p) {
  std::istringstream in{std::string(text)};
  std::string key;
  int found = 0;
  while (in >> key) {
    if (key == "run_id") {
      found += static_cast<bool>(in >> p->run_id);
    } else if (key == "env") {
      found += static_cast<bool>(in >> p->env);
    } else if (key == "algo") {
      found += static_cast<bool>(in >> p->algo);
    } else if (key == "steps") {
      found += static_cast<bool>(in >> p->steps);
    } else if (key == "identity_hash") {
      found += static_cast<bool>(in >> p->identity_hash);
    } else {
      std::string ignored;
      in >> ignored;  // a later key: left for the version that knows it
    }
  }
  CHER_THROW_UNLESS(found == 5, path, ": its section '", kIdentity,
                    "' lacks one of run_id, env, algo, steps, identity_hash");
}

std::string EncodeNets(const WeightsVersion& w) {
  std::ostringstream out;
  BinaryWriter writer(&out);
  writer.Write<int64_t>(static_cast<int64_t>(w.net_names.size()));
  for (size_t i = 0; i < w.net_names.size(); ++i) {
    writer.WriteString(w.net_names[i]);
    writer.WriteVector(w.net_params[i]);
  }
  writer.Check();
  return out.str();
}

WeightsVersion DecodeNets(std::string_view bytes, const std::string& path) {
  ViewStream in(bytes);
  BinaryReader reader(&in);
  WeightsVersion w;
  const auto nets = reader.Read<int64_t>();
  CHER_THROW_UNLESS(nets >= 1 && nets <= 8, path, ": its section '", kActing, "' holds ", nets,
                    " networks");
  for (int64_t i = 0; i < nets; ++i) {
    w.net_names.push_back(reader.ReadString());
    w.net_params.push_back(reader.ReadVector<float>());
  }
  return w;
}

}  // namespace

PolicyFile MakePolicyFile(const LearnerCore& core, const std::string& run_id,
                          const std::string& env, int64_t identity_hash,
                          const std::string& config_toml) {
  PolicyFile p;
  p.run_id = run_id;
  p.env = env;
  p.algo = AlgoName(core.config().algo);
  p.steps = core.metrics().steps;
  p.identity_hash = identity_hash;
  p.config_toml = config_toml;
  p.acting = core.PolicyWeights();
  p.acting.learner_steps = p.steps;
  p.worker = core.SaveWorkerForTransfer();
  return p;
}

std::string EncodePolicyFile(const PolicyFile& p) {
  const std::string identity = IdentityText(p), acting = EncodeNets(p.acting);
  std::vector<FileSection> sections = {
      {kIdentity, identity}, {kConfig, p.config_toml}, {kActing, acting}};
  if (!p.worker.empty()) sections.push_back({kWorker, p.worker});
  return EncodeSections(sections);
}

bool IsPolicyFile(const std::string& path) {
  std::string bytes;
  try {
    bytes = ReadWholeFile(path);
  } catch (const Error&) {
    return false;
  }
  if (!IsCheckedFile(bytes)) return false;
  try {
    const auto sections = DecodeSections(bytes, path);
    return !sections.empty() && sections.front().name == kIdentity;
  } catch (const Error&) {
    return true;  // it says it is one; ReadPolicyFile names the damage
  }
}

PolicyFile ReadPolicyFile(const std::string& path) {
  const std::string bytes = ReadWholeFile(path);
  CHER_THROW_UNLESS(IsCheckedFile(bytes), path,
                    " is not a policy file (it does not begin with checksummed sections)");
  const auto sections = DecodeSections(bytes, path);
  CHER_THROW_UNLESS(!sections.empty() && sections.front().name == kIdentity, path,
                    " is not a policy file (no section '", kIdentity,
                    "' first: a learner checkpoint is read by --checkpoint, not as a policy)");
  PolicyFile p;
  ParseIdentity(sections.front().bytes, path, &p);
  p.config_toml = std::string(SectionNamed(sections, kConfig, path).bytes);
  p.acting = DecodeNets(SectionNamed(sections, kActing, path).bytes, path);
  p.acting.learner_steps = p.steps;
  for (const FileSection& s : sections) {
    if (s.name == kWorker) p.worker = std::string(s.bytes);
  }
  return p;
}

}  // namespace cher::rl
