#pragma once
/// @file
/// `cher-coordinator status [DIR]`: what runs where, from the run files (config.toml,
/// progress.csv, eval.csv, summary.json, pids.json).

#include <iosfwd>
#include <string>

namespace cher::coordinator {

/// Prints one line per run in `dir` (a run directory, or a directory of runs such as a sweep or
/// the default `runs/`). @returns the number of runs listed. @throws cher::Error (the
/// coordinator's exit 1) when `dir` does not exist or is no directory, when the run directory
/// `dir` cannot be read (nothing is printed), or, once every run is listed, when some runs of a
/// directory of runs could not be read (each listed as unreadable, with its reason).
int PrintStatus(const std::string& dir, std::ostream& out);

}  // namespace cher::coordinator
