#pragma once
/// @file
/// Process lifecycle shared by every cher binary: die with the parent, and turn SIGINT/SIGTERM
/// into a stop request.

namespace cher {

/// Makes the kernel send SIGTERM to this process when its parent dies (PR_SET_PDEATHSIG), and
/// exits at once if the parent is already gone.
void DieWithParent();

/// Calls `request_stop` (which must only set a flag) on SIGINT and SIGTERM.
void OnStopSignal(void (*request_stop)());

}  // namespace cher
