#pragma once
/// @file
/// `cher-coordinator status [DIR]`: what runs where, from the run files (config.toml,
/// progress.csv, eval.csv, summary.json, pids.json), and for a run directory the actors its
/// learner hears (transport.csv).

#include <iosfwd>
#include <string>

namespace cher::coordinator {

/// Prints one line per run in `dir` (a run directory, or a directory of runs such as a sweep or
/// the default `runs/`). For a run directory, then a line naming the learner's host and one
/// line per actor incarnation transport.csv names (over every learner segment): its host, marked
/// "(remote)" when another than the learner's, id, incarnation, chunks, lost and when the
/// learner last heard it ("3s ago", reckoned on the learner's clock plus the file's age; "-"
/// where the file is too old to say). @returns the number of runs listed. @throws cher::Error (the
/// coordinator's exit 1) when `dir` does not exist or is no directory, when the run directory
/// `dir` cannot be read (nothing is printed), or, once every run is listed, when some runs of a
/// directory of runs could not be read (each listed as unreadable, with its reason).
int PrintStatus(const std::string& dir, std::ostream& out);

}  // namespace cher::coordinator
