#pragma once
/// @file
/// `cher-actor --final-eval POLICY --episodes N --out FILE` (run by `cher-coordinator evaluate`):
/// a finished run's kept policy played on the common episode set of its task — the same reset
/// seeds for every run and algorithm of the task, whatever their seeds or resumes — N
/// deterministic episodes per evaluation target, one CSV row each.

#include <cstdint>
#include <string>

namespace cher::actor {

/// The common episode set: episode e of target t (of T targets) resets from the
/// (t·N + e)-th draw of Rng(kCommonEpisodesSeed, kCommonEpisodesStream), for N episodes per
/// target. Its name goes into every row, so a later set is never mistaken for this one.
inline constexpr uint64_t kCommonEpisodesSeed = 20261224;
inline constexpr uint64_t kCommonEpisodesStream = 0xf1a1;
inline constexpr const char* kCommonEpisodesName = "common-v1";

struct FinalEvalOptions {
  std::string policy;  ///< a policy file (policy.ckpt)
  int episodes = 0;    ///< per evaluation target
  std::string out;     ///< the CSV to write (whole, then renamed into place)
  /// On a traffic task: the controlled vehicles drive as the humans do (IDM and noise), the
  /// policy's actions ignored: the all-human reference on the same episodes.
  bool as_human = false;
};

/// Plays and writes the episodes: columns episode_set, policy_steps, target, target_x, target_y
/// (empty without targets), episode, episode_seed, return, length, success, then the task's
/// other info values at the episode's end. Prints one summary line.
/// @throws cher::Error when the policy file is unusable or the file cannot be written.
void WriteFinalEval(const FinalEvalOptions& options);

}  // namespace cher::actor
