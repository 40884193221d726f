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
/// @returns the path of README.md. @throws cher::Error when `dir` holds no run, DIR/report cannot
/// be written (a read-only run directory), gnuplot fails, the run directory `dir` cannot be read
/// (its config.toml, or a finished run's damaged files: run_files.h), or, once the report of a
/// directory of runs is written, when some of its runs could not be read (the error names them;
/// the report lists them and leaves them out).
std::string WriteReport(const std::string& dir);

/// The report of the runs of every directory of `dirs` together (a run, or a folder of runs: two
/// sweeps to set side by side), written into `out` (README.md there), or into DIR/report when
/// `out` is empty and `dirs` is one directory. Configurations are told apart by their label
/// (ConfigurationLabel), whichever directory their runs are in. @throws cher::Error as the other,
/// and when several directories come without `out` or two hold a run of the same name.
std::string WriteReport(const std::vector<std::string>& dirs, const std::string& out);

/// The label of a run's configuration: "env algo" plus "λ=…", "δ=…" or "ρ=…" where set, and its
/// precision ("bf16") where it is not fp32.
std::string ConfigurationLabel(const RunSnapshot& run);

/// Mean and standard deviation of `values` at common step bins: values[i] is one run's series of
/// (steps, value) pairs; steps are rounded to the nearest multiple of `bin`. Bins with no finite
/// value are left out. Each row is (step, mean, std, count, min, max).
std::vector<std::array<double, 6>> MeanStdOverRuns(
    const std::vector<std::vector<std::pair<double, double>>>& series, double bin);

/// The gnuplot terminal to use: "pngcairo" when this gnuplot has it, else "png".
/// @throws cher::Error when gnuplot is not installed.
std::string GnuplotTerminal();

/// Text (a title, a label) as a gnuplot single-quoted string: quotes doubled, line breaks made
/// spaces (such a string ends at its line). Never double quotes: gnuplot runs what stands between
/// backquotes in those as a shell command.
std::string GnuplotQuoted(const std::string& s);

/// The file `file` as a gnuplot single-quoted string naming it from `from`, the folder gnuplot
/// runs in (RunGnuplot's script's): relative to it where the two share a root, so the path of
/// the run directory a user gave never stands in a script. @throws cher::Error when that name
/// holds a line break, which no gnuplot string can carry.
std::string GnuplotFile(const std::filesystem::path& from, const std::filesystem::path& file);

/// Writes `text` to `path` (a report's script, data or page). @throws cher::Error naming the
/// path and the reason when it cannot (a read-only or full file system).
void WriteReportFile(const std::filesystem::path& path, const std::string& text);

/// Runs gnuplot on `script`, which draws `png`: an argument vector (run_program.h), in the
/// script's folder, its output in `script`.log. @throws cher::Error, with the log's end, when
/// gnuplot fails or draws nothing.
void RunGnuplot(const std::filesystem::path& script, const std::filesystem::path& png);

}  // namespace cher::coordinator
