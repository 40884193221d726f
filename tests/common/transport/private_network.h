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

/// What an nftables rule does to a share of the namespace's multicast datagrams.
enum class WireFault {
  kRefuseSends,     ///< output hook drop: sendmsg fails with EPERM, as under a host firewall
  kLoseArrivals,    ///< input hook drop: the datagram is lost in the network, the sender unaware
  kDuplicateSends,  ///< output hook dup: the datagram is sent twice
};

/// The nft command that adds table `table` (family ip) with one rule doing `fault` to `percent` %
/// of the namespace's multicast datagrams (every one at 100). Only for a private namespace;
/// LiftWireFaultCommand(table) removes it.
std::string WireFaultCommand(const std::string& table, WireFault fault, int percent);
std::string LiftWireFaultCommand(const std::string& table);

}  // namespace cher::transport::testing
