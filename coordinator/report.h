#pragma once
/// @file
/// `cher-coordinator report DIR`: PNG plots drawn by gnuplot and a Markdown table in DIR/report/,
/// for one run (its curves) or a directory of runs such as a sweep (per configuration: curves of
/// the mean over seeds with a min–max band, runs that diverged drawn apart, dashed; and the
/// tables of report_tables.h: every seed's final figures, an interval named by its method, and
/// every pair of configurations compared).

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "coordinator/run_files.h"

namespace cher::coordinator {

/// Writes DIR/report/ (README.md, *.png, data/*.dat) for the run or runs in `dir`.
/// @returns the path of README.md. @throws cher::Error when `dir` holds no run or gnuplot fails.
std::string WriteReport(const std::string& dir);

/// The label of a run's configuration: "env algo" plus "λ=…", "δ=…" or "ρ=…" where set.
std::string ConfigurationLabel(const RunSnapshot& run);

/// Mean and standard deviation of `values` at common step bins: values[i] is one run's series of
/// (steps, value) pairs; steps are rounded to the nearest multiple of `bin`. Bins with no finite
/// value are left out. Each row is (step, mean, std, count, min, max).
std::vector<std::array<double, 6>> MeanStdOverRuns(
    const std::vector<std::vector<std::pair<double, double>>>& series, double bin);

/// The gnuplot terminal to use: "pngcairo" when this gnuplot has it, else "png".
/// @throws cher::Error when gnuplot is not installed.
std::string GnuplotTerminal();

/// `s` as a gnuplot single-quoted string.
std::string GnuplotQuoted(const std::string& s);

/// Runs gnuplot on `script`, which draws `png`. @throws cher::Error, naming the script's log,
/// when gnuplot fails or draws nothing.
void RunGnuplot(const std::filesystem::path& script, const std::filesystem::path& png);

}  // namespace cher::coordinator
