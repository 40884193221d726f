#pragma once
/// @file
/// RUN_DIR/identity.json, the run's seal: written when the run starts, checked whenever it is
/// resumed. It holds the run id, the environment and algorithm, the hash of every setting that
/// decides results (config/run_identity.h) with the config it was taken from, and the
/// fingerprints of the messages this build speaks (what its journal is written in). A resume
/// refuses a config.toml edited since, naming each changed key, and a build whose messages
/// differ; the way to change a setting is a new run.

#include <string>

#include "common/config/run_config.h"

namespace cher::coordinator {

/// The seal's file name in a run directory.
inline constexpr const char* kRunSealFile = "identity.json";

/// Writes `run_dir`'s seal for `config`. @throws cher::IoError when it cannot be written.
void WriteRunSeal(const std::string& run_dir, const config::RunConfig& config);

/// Checks `config` (the run directory's config.toml, as a resume reads it) against the seal.
/// @returns false when the run has no seal (it started before seals were written).
/// @throws cher::Error naming the run id, each changed setting (sealed → now) or each message
/// whose fingerprint differs, when any does; and for a malformed seal.
bool CheckRunSeal(const std::string& run_dir, const config::RunConfig& config);

}  // namespace cher::coordinator
