#pragma once
/// @file
/// The transport tests' private network: a forked child in a network namespace of its own, so
/// udpm:// traffic (and any nftables rule a test adds) never reaches the host's network.

#include <cstdio>
#include <string>
#include <utility>

namespace cher::transport::testing {

/// Exit status InPrivateNetwork returns where namespaces are not permitted (a test skips).
inline constexpr int kNoNamespace = 77;

/// Runs `body` in a forked child inside a fresh network namespace; returns its exit status and
/// what it wrote to `report`. kNoNamespace means namespaces are not permitted here.
std::pair<int, std::string> InPrivateNetwork(int (*body)(FILE* report));

/// Brings loopback up with multicast and a multicast route, inside the namespace; on failure
/// says so in `report` and returns false.
bool LoopbackMulticast(FILE* report);

/// The nft command that adds table `table` with an output rule refusing `percent` % of the
/// namespace's multicast datagrams (every one at 100): sendmsg then fails with EPERM, as under a
/// host firewall. Only for a private namespace; `nft delete table inet TABLE` lifts it.
std::string RefuseMulticastCommand(const std::string& table, int percent);

}  // namespace cher::transport::testing
