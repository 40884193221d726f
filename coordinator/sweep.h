#pragma once
/// @file
/// `cher-coordinator sweep`: the cartesian product of environments × algorithms × seeds ×
/// (λ or δ or cooperation ratio), each point one `train` run in the sweep directory, at most
/// --max-parallel at once, each on its own port. Resumable: points are bound to run ids in
/// runs.json, a finished run (summary.json) is skipped and an unfinished one resumed.
/// Cooperation-ratio points take δ = (1 − ρ)·J from HRL reference runs (run first, in the
/// sweep, or found under `reference`).

#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "coordinator/run_setup.h"
#include "coordinator/train.h"

namespace cher::coordinator {

/// A parsed sweep file.
struct SweepSpec {
  std::vector<std::string> envs;
  std::vector<std::string> algos;
  std::vector<uint64_t> seeds;
  std::vector<double> lambdas;            ///< cher points with fixed λ
  std::vector<double> deltas;             ///< cher points with target δ
  std::vector<double> coop_ratios;        ///< cher points with δ from the HRL reference
  std::string reference;                  ///< existing HRL reference runs; empty: run them here
  std::vector<uint64_t> reference_seeds;  ///< seeds of in-sweep reference runs (default: seeds)
  std::string base_toml;                  ///< [base]: a run config applied to every point
  std::string canonical;  ///< the whole file re-serialized, to compare two sweep files
};

/// One run of a sweep.
struct SweepPoint {
  std::string key;  ///< "point-maze/cher/s0/lambda=0.01": stable name of the point
  std::string env;
  std::string algo;
  uint64_t seed = 0;
  std::optional<double> lambda;
  std::optional<double> delta;
  std::optional<double> coop_ratio;
  bool reference = false;  ///< an HRL run that cooperation points of `env` derive δ from
};

/// What a sweep does with a point now.
enum class PointAction { kStart, kResume, kSkip };

/// Parses a sweep file. @throws cher::Error naming the key and `source`.
SweepSpec ParseSweep(const std::string& text, const std::string& source);

/// Reads and parses a sweep file. @throws cher::Error when unreadable or invalid.
SweepSpec LoadSweep(const std::string& path);

/// The points, reference runs first, then in env, algo, value, seed order; no key twice.
std::vector<SweepPoint> ExpandSweep(const SweepSpec& spec);

/// Checks that `sweep_dir` is empty, or holds this very sweep (its sweep.toml parses to the same
/// canonical form), and writes sweep.toml. @throws cher::Error when it holds another sweep or
/// runs of no sweep.
void PrepareSweepDir(const std::string& sweep_dir, const std::string& sweep_text,
                     const SweepSpec& spec);

/// Binds every point to a run id (runs.json, under a lock so parallel jobs agree); existing
/// bindings are kept. @returns key → run id.
std::map<std::string, std::string> AssignRunIds(const std::string& sweep_dir,
                                                const std::vector<SweepPoint>& points);

/// Start, resume or skip, from the point's run directory.
PointAction ActionFor(const std::string& sweep_dir, const std::string& run_id);

/// The run config text of `point` (the base plus the point's values; δ of a cooperation point
/// from `reference_j`). @throws cher::Error when a cooperation point has no J.
std::string PointConfigText(const SweepSpec& spec, const SweepPoint& point,
                            std::optional<double> reference_j, const std::string& reference);

/// J for the cooperation points of `env`: from spec.reference, else from the sweep's own
/// finished reference runs. nullopt while those have not finished.
/// @throws cher::Error when the reference holds no usable run.
std::optional<double> SweepReferenceJ(const std::string& sweep_dir, const SweepSpec& spec,
                                      const std::vector<SweepPoint>& points,
                                      const std::map<std::string, std::string>& run_ids,
                                      const std::string& env, std::string* reference);

/// Resolves the run config of every point that would start afresh (ActionFor kStart; or only
/// point `only`, an index into `points`) as its `train` would: the shipped config, the sweep's
/// base and the point's values against the environment (each built once), with its learner's
/// memory, and its threads for `concurrent_runs` runs at once; a cooperation point takes a
/// stand-in J, its references not having run. Starts nothing; its scratch file under
/// `sweep_dir`/points is removed. @throws cher::Error naming the point (index and key) and why
/// its run would refuse it.
void CheckPointConfigs(const std::string& sweep_dir, const SweepSpec& spec,
                       const std::vector<SweepPoint>& points,
                       const std::map<std::string, std::string>& run_ids, const SpecProvider& specs,
                       int concurrent_runs, std::optional<int> only = std::nullopt);

/// Writes results.csv: one row per finished run of the sweep, in point order.
/// @returns the number of rows.
int WriteResultsCsv(const std::string& sweep_dir, const std::vector<SweepPoint>& points,
                    const std::map<std::string, std::string>& run_ids);

/// The header of results.csv.
extern const char* const kResultsHeader;

/// How a sweep runs.
struct SweepOptions {
  std::string out;       ///< the sweep directory
  int max_parallel = 0;  ///< 0: cores / 2, at least 1
  /// Run only this point index (a Slurm array task); one outside [0, points) is refused.
  std::optional<int> only_point;
  bool merge_only = false;  ///< write results.csv and the report, run nothing
  bool plan_only = false;   ///< write sweep.toml and runs.json, print the points, run nothing
  TrainOptions train;       ///< for each run (out, run_id, resume_dir are set per point)
};

/// Runs `sweep`. @returns the exit code (0 all finished, 1 a run failed, 2 bad sweep file).
int RunSweep(const std::string& sweep_file, const SweepOptions& options, const SpecProvider& specs,
             std::ostream& out, std::ostream& err);

/// The default parallelism: half the cores, at least 1.
int DefaultMaxParallel();

}  // namespace cher::coordinator
