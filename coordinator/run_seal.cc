#include "coordinator/run_seal.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "common/config/run_identity.h"
#include "common/messages/message_fields.h"
#include "common/util/atomic_file.h"
#include "common/util/check.h"

namespace cher::coordinator {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// every message this build's processes speak, by LCM type name
json MessageFingerprints() {
  json out = json::object();
  std::apply(
      [&out](auto... description) {
        ((out[std::string(decltype(description)::kLcmName)] =
              std::to_string(fields::LcmFingerprint<decltype(description)>())),
         ...);
      },
      fields::AllFields{});
  return out;
}

}  // namespace

void WriteRunSeal(const std::string& run_dir, const config::RunConfig& config) {
  const json seal = {{"run_id", config.run.run_id},
                     {"env", config.run.env},
                     {"algo", config.run.algo},
                     {"identity_hash", std::to_string(config::IdentityHash(config))},
                     {"messages", MessageFingerprints()},
                     {"config", config::ToToml(config)}};
  WriteFileAtomically((fs::path(run_dir) / kRunSealFile).string(), seal.dump(2) + "\n");
}

bool CheckRunSeal(const std::string& run_dir, const config::RunConfig& config) {
  const fs::path path = fs::path(run_dir) / kRunSealFile;
  if (!fs::exists(path)) return false;
  json seal;
  config::RunConfig sealed;
  try {
    std::ifstream in(path);
    seal = json::parse(in);
    sealed = config::ParseRunConfig(seal.at("config").get<std::string>(), path.string());
  } catch (const std::exception& e) {
    CHER_THROW_UNLESS(false, path.string(), " is damaged (", e.what(),
                      "): the run's identity cannot be checked; it is not resumed");
  }
  const std::string id = seal.value("run_id", "");
  CHER_THROW_UNLESS(id == config.run.run_id, "config.toml names run ", config.run.run_id,
                    " but this run directory is sealed as run ", id,
                    "; a run directory holds one run");
  std::string changed;
  for (const std::string& line : config::IdentityDifferences(sealed, config)) {
    changed += "\n  " + line;
  }
  CHER_THROW_UNLESS(changed.empty(), "run ", id,
                    "'s config.toml was changed after it started:", changed,
                    "\na changed setting makes another run: start one (train --config) instead "
                    "of resuming this one");
  const json ours = MessageFingerprints();
  const json theirs = seal.value("messages", json::object());
  std::string differ;
  for (const auto& [name, fingerprint] : theirs.items()) {
    if (!ours.contains(name)) {
      differ += "\n  " + name + ": this build has no such message";
    } else if (ours[name] != fingerprint) {
      differ += "\n  " + name + ": fingerprint " + fingerprint.get<std::string>() + " → " +
                ours[name].get<std::string>();
    }
  }
  CHER_THROW_UNLESS(differ.empty(), "run ", id,
                    " was started by a build whose messages differ from this one's:", differ,
                    "\nresume it with the build that started it (its journal is written in "
                    "those messages)");
  return true;
}

}  // namespace cher::coordinator
