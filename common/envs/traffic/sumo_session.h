#pragma once
/// @file
/// What every traffic environment needs around libsumo: a private temporary directory, the SUMO
/// network tool, and the process's single libsumo simulation handed between instances. This
/// header does not include libsumo, so users of the environments never see SUMO's headers.

#include <string>
#include <vector>

namespace cher::envs::traffic::internal {

/// A fresh private directory under $TMPDIR (or /tmp), removed with its contents at destruction.
class TempDir {
 public:
  /// Creates the directory `<tmp>/<prefix>XXXXXX`. @throws cher::Error when it cannot.
  explicit TempDir(const std::string& prefix);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  /// The directory's absolute path.
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// The path of SUMO tool `name` ("netconvert"), looked up on PATH and then in $SUMO_HOME/bin.
/// @throws cher::Error naming the Debian package `sumo` when it is not found.
std::string FindSumoTool(const std::string& name);

/// Runs `args` (args[0] is the program's path) as an argument vector (run_program.h: no shell,
/// the child dies with this process) with standard output and error appended to `log_path`.
/// @throws cher::Error with the command and the log's tail when it cannot start or fails.
void RunTool(const std::vector<std::string>& args, const std::string& log_path);

/// Writes `text` to `path`, replacing it. @throws cher::Error when the file cannot be written.
void WriteTextFile(const std::string& path, const std::string& text);

/// One environment's claim on the process's libsumo simulation (libsumo runs one simulation per
/// process). Load() takes the simulation over, closing whichever instance held it; an instance
/// that lost it must Load() again before stepping.
class SumoSession {
 public:
  SumoSession() = default;
  /// Closes the simulation when this instance holds it.
  ~SumoSession();
  SumoSession(const SumoSession&) = delete;
  SumoSession& operator=(const SumoSession&) = delete;

  /// Closes any loaded simulation and loads one with the `sumo` command-line `args`.
  /// @throws cher::Error with SUMO's message when SUMO rejects the arguments or files.
  void Load(const std::vector<std::string>& args);

  /// Whether this instance holds the loaded simulation.
  bool owns() const;

  /// Closes the simulation when this instance holds it.
  void Close();
};

}  // namespace cher::envs::traffic::internal
