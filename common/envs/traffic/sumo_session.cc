#include "common/envs/traffic/sumo_session.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <libsumo/libsumo.h>

#include "common/util/check.h"
#include "common/util/run_program.h"

namespace cher::envs::traffic::internal {
namespace {

// The instance that loaded the current simulation; libsumo keeps one per process.
const SumoSession* g_owner = nullptr;

bool IsExecutable(const std::string& path) { return ::access(path.c_str(), X_OK) == 0; }

std::string Tail(const std::string& path, size_t max_chars) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string all = text.str();
  return all.size() <= max_chars ? all : all.substr(all.size() - max_chars);
}

}  // namespace

TempDir::TempDir(const std::string& prefix) {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern =
      std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/" + prefix + "XXXXXX";
  std::vector<char> buffer(pattern.begin(), pattern.end());
  buffer.push_back('\0');
  CHER_THROW_UNLESS(::mkdtemp(buffer.data()) != nullptr, "cannot create a temporary directory ",
                    pattern, ": ", std::strerror(errno));
  path_ = buffer.data();
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::string FindSumoTool(const std::string& name) {
  const char* path_env = std::getenv("PATH");
  std::stringstream dirs(path_env != nullptr ? path_env : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && IsExecutable(dir + "/" + name)) return dir + "/" + name;
  }
  const char* home = std::getenv("SUMO_HOME");
  if (home != nullptr && IsExecutable(std::string(home) + "/bin/" + name)) {
    return std::string(home) + "/bin/" + name;
  }
  CHER_THROW_UNLESS(false, "SUMO's tool '", name,
                    "' was not found on PATH or in $SUMO_HOME/bin; the traffic environments need "
                    "the Debian package 'sumo' (apt-get install sumo)");
  return {};
}

void RunTool(const std::vector<std::string>& args, const std::string& log_path) {
  CHER_DEMAND(!args.empty());
  std::string command;
  for (const auto& arg : args) command += (command.empty() ? "" : " ") + arg;
  ProgramResult result;
  try {
    result = RunProgram({args, "", log_path});
  } catch (const std::exception& e) {
    CHER_THROW_UNLESS(false, "cannot start '", command, "': ", e.what(),
                      "; the traffic environments need the Debian package 'sumo'");
  }
  CHER_THROW_UNLESS(result.ok(), "'", command, "' failed (", result.Describe(), "); its log ",
                    log_path, " ends:\n", Tail(log_path, 2000));
}

void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text;
  out.close();
  CHER_THROW_UNLESS(out.good(), "cannot write ", path);
}

SumoSession::~SumoSession() { Close(); }

void SumoSession::Load(const std::vector<std::string>& args) {
  if (libsumo::Simulation::isLoaded()) libsumo::Simulation::close();
  g_owner = nullptr;
  try {
    libsumo::Simulation::load(args);
  } catch (const std::exception& e) {
    std::string command;
    for (const auto& arg : args) command += " " + arg;
    CHER_THROW_UNLESS(false, "SUMO did not load the simulation (sumo", command, "): ", e.what());
  }
  g_owner = this;
}

bool SumoSession::owns() const { return g_owner == this && libsumo::Simulation::isLoaded(); }

void SumoSession::Close() {
  if (g_owner != this) return;
  g_owner = nullptr;
  try {
    if (libsumo::Simulation::isLoaded()) libsumo::Simulation::close();
  } catch (const std::exception&) {
    // closing runs from destructors: a failure to shut SUMO down must not throw from here
  }
}

}  // namespace cher::envs::traffic::internal
