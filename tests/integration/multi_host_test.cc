// A run spread over hosts as docs/CLUSTER.md describes, on the LAN of network namespaces that
// tests/net_hosts.sh builds around this test (its CTest emulator): the learner and the eval actor
// on the learner host, training actors 0 and 1 on the two actor hosts from copies of the run's
// resolved config.toml, everything over LCM multicast with ttl=1 across the hosts' bridge.
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

namespace fs = std::filesystem;

// A fixed port: the hosts are this test's alone, so no other run can hold it.
constexpr const char* kLanUrl = "udpm://239.255.76.67:7731?ttl=1&recv_buf_size=8388608";

// The namespace of a host of tests/net_hosts.sh, or empty when the test runs outside it.
std::string Host(const char* variable) {
  const char* name = std::getenv(variable);
  return name == nullptr ? "" : name;
}

// The hosts of tests/net_hosts.sh, or why there are none (the test then skips).
struct Lan {
  std::string learner, switch_ns, actors[2];
  std::string why_not;
};

Lan Hosts() {
  Lan lan;
  if (const char* why = std::getenv("CHER_HOSTS_UNAVAILABLE")) {
    lan.why_not = std::string("tests/net_hosts.sh could not make the hosts: ") + why;
    return lan;
  }
  lan.learner = Host("CHER_HOST_LEARNER");
  lan.switch_ns = Host("CHER_HOST_SWITCH");
  lan.actors[0] = Host("CHER_HOST_ACTOR_A");
  lan.actors[1] = Host("CHER_HOST_ACTOR_B");
  if (lan.learner.empty() || lan.switch_ns.empty() || lan.actors[0].empty() ||
      lan.actors[1].empty()) {
    lan.why_not = "not run under tests/net_hosts.sh (ctest runs it there)";
  }
  return lan;
}

// A small point-maze run on the LAN URL, which goes into [run] where a LAN run's coordinator
// would write it.
std::string LanConfig(int64_t steps, uint64_t seed) {
  std::string toml = SmallPointMazeConfig(steps, seed);
  toml.replace(toml.find("[run]\n"), 6, "[run]\nlcm_url = \"" + std::string(kLanUrl) + "\"\n");
  return toml;
}

// Starts training actors 0 and 1 on the two actor hosts, each from its own copy of the run's
// resolved config, as scp would bring it; returns the copies' paths.
std::vector<std::string> StartActorsOnTheirHosts(TestRun& run, const Lan& lan) {
  std::vector<std::string> copies;
  for (int id = 0; id < 2; ++id) {
    const fs::path copy =
        fs::path(run.run_dir()).parent_path() / ("actor-host-" + std::to_string(id) + ".toml");
    fs::copy_file(run.config_path(), copy);
    copies.push_back(copy.string());
    run.Start("actor" + std::to_string(id), {}, copy.string(), lan.actors[id]);
  }
  return copies;
}

// The sum of `column` over the transport rows of `actor` (one per incarnation).
int64_t Column(const CsvRows& rows, const std::string& actor, const std::string& column) {
  int64_t sum = 0;
  for (const auto& row : rows) {
    if (row.at("actor") == actor) sum += std::stoll(row.at(column));
  }
  return sum;
}

// The steps per chunk an actor's log says it sends ("chunks of N steps, one Ethernet frame
// each"), or 0 when it says none.
int ChunkStepsSaid(const std::string& log) {
  std::smatch match;
  if (!std::regex_search(log, match, std::regex("chunks of ([0-9]+) steps, one Ethernet frame"))) {
    return 0;
  }
  return std::stoi(match.str(1));
}

TEST(MultiHostTest, ActorsOnTwoOtherHostsFeedTheLearnerOverTtlOne) {
  const Lan lan = Hosts();
  if (!lan.why_not.empty()) GTEST_SKIP() << lan.why_not;
  TestRun run(LanConfig(4000, 7));
  ASSERT_EQ(run.config().run.lcm_url, kLanUrl);
  run.Start("learner", {}, "", lan.learner);
  run.Start("eval", {}, "", lan.learner);
  StartActorsOnTheirHosts(run, lan);

  ASSERT_EQ(run.Wait("learner", 150), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1", "eval"}) {
    EXPECT_EQ(run.Wait(name, 30), 0) << name << "\n" << run.Log(name);
  }
  // on the LAN each actor sends chunks of one Ethernet frame, fewer steps than actor.chunk_steps
  // (50), and says how many
  const int chunk = ChunkStepsSaid(run.Log("actor0"));
  ASSERT_GT(chunk, 0) << run.Log("actor0");
  EXPECT_LT(chunk, 50);
  EXPECT_EQ(ChunkStepsSaid(run.Log("actor1")), chunk) << run.Log("actor1");
  // the budget is reached by whole chunks
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  EXPECT_GE(std::stoll(progress.back().at("steps")), 4000);
  EXPECT_LT(std::stoll(progress.back().at("steps")), 4000 + chunk);

  // both remote actors' chunks reached the learner, none lost on the bridge and none rejected
  // (the copies hash as the learner's config); a loaded machine may drop a datagram or two
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  int64_t steps = 0;
  for (const char* id : {"0", "1"}) {
    const int64_t chunks = Column(transport, id, "chunks");
    EXPECT_GT(chunks, 10) << "actor " << id;
    EXPECT_LE(Column(transport, id, "lost"), 2) << "actor " << id;
    EXPECT_EQ(Column(transport, id, "rejected_config"), 0) << "actor " << id;
    // no chunk holds more than `chunk` steps
    EXPECT_LE(Column(transport, id, "steps"), chunks * chunk) << "actor " << id;
    steps += Column(transport, id, "steps");
  }
  EXPECT_GE(steps, 4000);
  // and the eval actor on the learner's host evaluated the run's grid
  EXPECT_FALSE(ReadCsv(run.run_dir() + "/eval.csv").empty());
}

// What transport.csv says of `actor` now (the learner rewrites it every log interval), summed
// over its incarnations; `rows` gets how many incarnations it has.
int64_t Now(const TestRun& run, const std::string& actor, const std::string& column,
            size_t* rows = nullptr) {
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  if (rows != nullptr) {
    *rows = 0;
    for (const auto& row : transport) *rows += row.at("actor") == actor ? 1 : 0;
  }
  return Column(transport, actor, column);
}

// Cuts host `port` (its switch port, "p-<host>") off the LAN, or heals it: a bridge rule in the
// switch's namespace drops every frame to or from that port, as a pulled cable would; the host
// itself notices nothing (its sends succeed).
bool CutOff(const std::string& switch_ns, const std::string& port, bool cut) {
  const std::string in_switch = "/usr/sbin/ip netns exec " + switch_ns + " ";
  const std::string command =
      cut ? in_switch + "nft add table bridge cher_cut && " + in_switch +
                "nft add chain bridge cher_cut forward '{ type filter hook forward priority 0; }' "
                "&& " +
                in_switch + "nft add rule bridge cher_cut forward iifname " + port + " drop && " +
                in_switch + "nft add rule bridge cher_cut forward oifname " + port + " drop"
          : in_switch + "nft delete table bridge cher_cut";
  return std::system(command.c_str()) == 0;
}

// An actor host cut off the LAN for 10 s, less than its actor waits for a silent learner
// (actor.learner_timeout_s = 20): the run goes on with the other host meanwhile; the cut actor
// acts on until its credit runs out, and what it sent into the cut is lost; healed, the same
// incarnation's chunks are accepted again, the gap counted as lost against it, and it takes the
// learner's newer weights (docs/RELIABILITY.md).
TEST(MultiHostTest, AnActorHostCutOffForTenSecondsRejoinsWithItsGapCounted) {
  const Lan lan = Hosts();
  if (!lan.why_not.empty()) GTEST_SKIP() << lan.why_not;
  // a budget the test never reaches: it stops the run itself once actor 0 is back
  TestRun run(LanConfig(100000000, 9));
  run.Start("learner", {}, "", lan.learner);
  StartActorsOnTheirHosts(run, lan);
  ASSERT_TRUE(run.WaitFor([&] { return Now(run, "0", "chunks") >= 20; }, 60)) << run.Log("learner");

  ASSERT_TRUE(CutOff(lan.switch_ns, "p-actor-a", true)) << "nft could not add the bridge rule";
  std::this_thread::sleep_for(std::chrono::seconds(1));  // what was on its way has arrived
  const int64_t chunks_at_cut = Now(run, "0", "chunks");
  const int64_t version_at_cut = Now(run, "0", "last_version");
  const int64_t other_at_cut = Now(run, "1", "chunks");
  std::this_thread::sleep_for(std::chrono::seconds(9));
  EXPECT_EQ(Now(run, "0", "chunks"), chunks_at_cut) << "a chunk crossed the cut";
  EXPECT_GT(Now(run, "1", "chunks"), other_at_cut + 10) << "the run stopped with the cut host";
  ASSERT_TRUE(CutOff(lan.switch_ns, "p-actor-a", false));

  // healed: the same incarnation feeds the learner again, on newer weights
  EXPECT_TRUE(run.WaitFor([&] { return Now(run, "0", "chunks") >= chunks_at_cut + 20; }, 30))
      << run.Log("actor0");
  EXPECT_TRUE(run.WaitFor([&] { return Now(run, "0", "last_version") > version_at_cut; }, 10));
  run.Signal("learner", SIGINT);
  ASSERT_EQ(run.Wait("learner", 60), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1"}) {
    EXPECT_EQ(run.Wait(name, 30), 0) << name << "\n" << run.Log(name);
  }
  size_t incarnations = 0;
  const int64_t lost = Now(run, "0", "lost", &incarnations);
  EXPECT_EQ(incarnations, 1u) << "the cut actor was restarted, not healed";
  // what it sent into the cut: at most its credit's worth (credit_steps 200, in chunks of one
  // frame) and the chunk in flight; none where it was waiting for credit when the cut came
  const int chunk = ChunkStepsSaid(run.Log("actor0"));
  ASSERT_GT(chunk, 0) << run.Log("actor0");
  EXPECT_LE(lost, 200 / chunk + 1);
  std::cout << "cut 10 s: actor 0 lost " << lost << " chunks, " << chunks_at_cut
            << " before the cut and " << Now(run, "0", "chunks") - chunks_at_cut << " after\n";
  EXPECT_EQ(Now(run, "1", "lost"), 0);
}

// Loses `percent` % of the frames the switch forwards, at random (nftables family bridge, in the
// switch's namespace), until Lift: the loss of a busy or faulty LAN, which neither end sees.
bool LoseInTheSwitch(const std::string& switch_ns, int percent) {
  const std::string in_switch = "/usr/sbin/ip netns exec " + switch_ns + " ";
  const std::string command =
      in_switch + "nft add table bridge cher_loss && " + in_switch +
      "nft add chain bridge cher_loss forward '{ type filter hook forward priority 0; }' && " +
      in_switch + "nft add rule bridge cher_loss forward numgen random mod 100 lt " +
      std::to_string(percent) + " drop";
  return std::system(command.c_str()) == 0;
}

// The count an actor's exit line gives for "weights versions completed N" (-1 when none).
int64_t VersionsCompleted(const std::string& log) {
  std::smatch match;
  if (!std::regex_search(log, match, std::regex("weights versions completed ([0-9]+)"))) return -1;
  return std::stoll(match.str(1));
}

// Behind a switch losing 5 % of its frames, the remote actors still complete weights versions and
// act on them: each fragment is one frame (not the 41 of a 60 KB datagram, lost whole when any
// one is), and every resend, on its own clock, sends the newest version in three copies whose
// holes the others fill. Before, a remote actor completed none at 5 % and acted on its initial
// weights the whole run (docs/CLUSTER.md).
TEST(MultiHostTest, BehindASwitchLosingFivePercentTheRemoteActorsCompleteWeightsVersions) {
  const Lan lan = Hosts();
  if (!lan.why_not.empty()) GTEST_SKIP() << lan.why_not;
  // the paper's networks (a 545 KB version: 10 datagrams of 60 KB, 433 frames), and a version
  // more often than a resend (every 100 updates: several a second), as in a real run
  std::string toml = LanConfig(100000000, 11);
  for (int level = 0; level < 2; ++level) {
    toml.replace(toml.find("hidden = [64, 64]"), 17, "hidden = [256, 256]");
  }
  TestRun run(toml);
  ASSERT_TRUE(LoseInTheSwitch(lan.switch_ns, 5)) << "nft could not add the bridge rule";
  run.Start("learner", {}, "", lan.learner);
  StartActorsOnTheirHosts(run, lan);
  // each remote actor's chunks say it acts on a learned version, and then on a newer one
  ASSERT_TRUE(run.WaitFor(
      [&] { return Now(run, "0", "last_version") >= 1 && Now(run, "1", "last_version") >= 1; }, 60))
      << run.Log("learner");
  const int64_t first[2] = {Now(run, "0", "last_version"), Now(run, "1", "last_version")};
  EXPECT_TRUE(run.WaitFor(
      [&] {
        return Now(run, "0", "last_version") > first[0] && Now(run, "1", "last_version") > first[1];
      },
      30))
      << "acted on versions " << first[0] << " and " << first[1] << " only";
  EXPECT_NE(run.Log("learner").find("fragments of "), std::string::npos) << run.Log("learner");
  run.Signal("learner", SIGINT);
  ASSERT_EQ(run.Wait("learner", 60), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1"}) {
    EXPECT_EQ(run.Wait(name, 30), 0) << name << "\n" << run.Log(name);
    EXPECT_GE(VersionsCompleted(run.Log(name)), 2) << run.Log(name);
  }
  std::cout << "5 % of frames lost in the switch: the remote actors completed "
            << VersionsCompleted(run.Log("actor0")) << " and "
            << VersionsCompleted(run.Log("actor1")) << " weights versions, staleness "
            << Now(run, "0", "staleness") << " and " << Now(run, "1", "staleness") << "\n";
}

// The learner's host cut off from every actor for longer than they wait for a silent learner
// (actor.learner_timeout_s = 3): each actor gives the learner up and exits 1 saying so; the
// learner, which nothing tells to stop, waits and keeps its files current; healed, an actor
// started again is a new incarnation of its id and feeds the same run (docs/RELIABILITY.md).
TEST(MultiHostTest, ALearnerCutOffFromEveryActorWaitsAndTakesTheActorsStartedAgain) {
  const Lan lan = Hosts();
  if (!lan.why_not.empty()) GTEST_SKIP() << lan.why_not;
  std::string toml = LanConfig(100000000, 10);
  const std::string timeout = "learner_timeout_s = 20";
  ASSERT_NE(toml.find(timeout), std::string::npos);
  toml.replace(toml.find(timeout), timeout.size(), "learner_timeout_s = 3");
  TestRun run(toml);
  run.Start("learner", {}, "", lan.learner);
  const std::vector<std::string> copies = StartActorsOnTheirHosts(run, lan);
  // both actors must have found the learner before the cut: one still starting says instead that
  // no learner answered, which is another behaviour (a slow start on a loaded machine did that)
  ASSERT_TRUE(run.WaitFor(
      [&] { return Now(run, "0", "chunks") >= 10 && Now(run, "1", "chunks") >= 10; }, 60))
      << run.Log("learner");

  ASSERT_TRUE(CutOff(lan.switch_ns, "p-learner", true)) << "nft could not add the bridge rule";
  for (const char* name : {"actor0", "actor1"}) {
    EXPECT_EQ(run.Wait(name, 15), 1) << name << "\n" << run.Log(name);
    EXPECT_NE(run.Log(name).find("the learner has been silent for 3"), std::string::npos)
        << run.Log(name);
  }
  // the learner waits, writing its progress rows as ever
  const size_t rows_when_alone = ReadCsv(run.run_dir() + "/progress.csv").size();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_TRUE(run.Running("learner")) << run.Log("learner");
  EXPECT_GT(ReadCsv(run.run_dir() + "/progress.csv").size(), rows_when_alone);
  ASSERT_TRUE(CutOff(lan.switch_ns, "p-learner", false));

  // healed: actor 0 started again joins as a new incarnation
  const int64_t chunks_before = Now(run, "0", "chunks");
  run.Start("actor0", {}, copies[0], lan.actors[0]);
  size_t incarnations = 0;
  EXPECT_TRUE(
      run.WaitFor([&] { return Now(run, "0", "chunks", &incarnations) >= chunks_before + 10; }, 30))
      << run.Log("actor0");
  EXPECT_EQ(incarnations, 2u);
  run.Signal("learner", SIGINT);
  ASSERT_EQ(run.Wait("learner", 60), 0) << run.Log("learner");
  EXPECT_EQ(run.Wait("actor0", 30), 0) << run.Log("actor0");
}

}  // namespace
}  // namespace cher::testing
