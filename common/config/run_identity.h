#pragma once
/// @file
/// What makes a run the run it is, for the checks a resume makes: its id and every setting that
/// decides its results. The LCM URL (a resumed run may get another port) and the learner's
/// thread count (it changes wall time only, never a result: docs/FIDELITY.md) may differ between
/// the segments of one run; nothing else may.

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "common/config/run_config.h"

namespace cher::config {

/// `config` with the settings a segment may change cleared.
inline RunConfig IdentityPart(RunConfig config) {
  config.run.lcm_url.clear();
  config.learner.threads = 0;
  return config;
}

/// The hash of every setting that decides the run's results (ConfigHash of IdentityPart); the
/// run id is apart from it.
inline int64_t IdentityHash(const RunConfig& config) { return ConfigHash(IdentityPart(config)); }

/// The lines of the resolved TOML in which `now` differs from `sealed`, outside the settings a
/// segment may change, each as "key: sealed → now" with its section: empty when they agree.
inline std::vector<std::string> IdentityDifferences(const RunConfig& sealed, const RunConfig& now) {
  auto lines = [](const RunConfig& c) {
    std::vector<std::string> out;
    std::istringstream in(ToToml(IdentityPart(c)));
    std::string section, line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (line[0] == '[') {
        section = line.substr(1, line.find(']') - 1);
        continue;
      }
      out.push_back(section + "." + line);
    }
    return out;
  };
  const std::vector<std::string> a = lines(sealed), b = lines(now);
  std::vector<std::string> differences;
  auto key_of = [](const std::string& line) { return line.substr(0, line.find(" =")); };
  for (const std::string& x : a) {
    bool found = false;
    for (const std::string& y : b) {
      if (key_of(x) != key_of(y)) continue;
      found = true;
      if (x != y)
        differences.push_back(key_of(x) + ": " + x.substr(x.find("= ") + 2) + " → " +
                              y.substr(y.find("= ") + 2));
    }
    if (!found) differences.push_back(key_of(x) + ": " + x.substr(x.find("= ") + 2) + " → (none)");
  }
  for (const std::string& y : b) {
    bool found = false;
    for (const std::string& x : a) found |= key_of(x) == key_of(y);
    if (!found) differences.push_back(key_of(y) + ": (none) → " + y.substr(y.find("= ") + 2));
  }
  return differences;
}

}  // namespace cher::config
