#pragma once
// Tests with a real eval actor (shared helper): what its log says it played.

#include <cstdint>
#include <regex>
#include <string>
#include <utility>
#include <vector>

namespace cher::testing {

/// The eval actor's "evaluated version V (step S): success X, episodes A..B of the evaluation
/// stream" lines of `log`, as (S, A): which block of episodes each evaluation played.
inline std::vector<std::pair<int64_t, int64_t>> EvaluatedStepsAndFirstDraws(
    const std::string& log) {
  std::vector<std::pair<int64_t, int64_t>> out;
  const std::regex pattern(R"(\(step ([0-9]+)\): success [0-9.]+, episodes ([0-9]+)\.\.)");
  for (auto it = std::sregex_iterator(log.begin(), log.end(), pattern);
       it != std::sregex_iterator(); ++it) {
    out.emplace_back(std::stoll((*it)[1]), std::stoll((*it)[2]));
  }
  return out;
}

}  // namespace cher::testing
