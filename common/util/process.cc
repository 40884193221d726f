#include "common/util/process.h"

#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>

namespace cher {
namespace {

void (*g_request_stop)() = nullptr;

extern "C" void HandleStopSignal(int) {
  if (g_request_stop) g_request_stop();
}

}  // namespace

void DieWithParent() {
  const pid_t parent = getppid();
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  // the parent may have died before the prctl: then we were reparented already
  if (getppid() != parent) std::_Exit(1);
}

void OnStopSignal(void (*request_stop)()) {
  g_request_stop = request_stop;
  struct sigaction action {};
  action.sa_handler = HandleStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace cher
