// A run spread over hosts as docs/CLUSTER.md describes, on the LAN of network namespaces that
// tests/net_hosts.sh builds around this test (its CTest emulator): the learner and the eval actor
// on the learner host, training actors 0 and 1 on the two actor hosts from copies of the run's
// resolved config.toml, everything over LCM multicast with ttl=1 across the hosts' bridge.
#include <cstdlib>
#include <filesystem>
#include <string>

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

// The sum of `column` over the transport rows of `actor` (one per incarnation).
int64_t Column(const CsvRows& rows, const std::string& actor, const std::string& column) {
  int64_t sum = 0;
  for (const auto& row : rows) {
    if (row.at("actor") == actor) sum += std::stoll(row.at(column));
  }
  return sum;
}

TEST(MultiHostTest, ActorsOnTwoOtherHostsFeedTheLearnerOverTtlOne) {
  if (const char* why = std::getenv("CHER_HOSTS_UNAVAILABLE")) {
    GTEST_SKIP() << "tests/net_hosts.sh could not make the hosts: " << why;
  }
  const std::string learner_host = Host("CHER_HOST_LEARNER");
  const std::string actor_hosts[] = {Host("CHER_HOST_ACTOR_A"), Host("CHER_HOST_ACTOR_B")};
  if (learner_host.empty() || actor_hosts[0].empty() || actor_hosts[1].empty()) {
    GTEST_SKIP() << "not run under tests/net_hosts.sh (ctest runs it there)";
  }

  // the LAN URL goes into [run], where a LAN run's coordinator would write it
  std::string toml = SmallPointMazeConfig(4000, 7);
  toml.replace(toml.find("[run]\n"), 6, "[run]\nlcm_url = \"" + std::string(kLanUrl) + "\"\n");
  TestRun run(toml);
  ASSERT_EQ(run.config().run.lcm_url, kLanUrl);
  run.Start("learner", {}, "", learner_host);
  run.Start("eval", {}, "", learner_host);
  // each actor host gets its own copy of the resolved config, as scp would bring it
  for (int id = 0; id < 2; ++id) {
    const fs::path copy =
        fs::path(run.run_dir()).parent_path() / ("actor-host-" + std::to_string(id) + ".toml");
    fs::copy_file(run.config_path(), copy);
    run.Start("actor" + std::to_string(id), {}, copy.string(), actor_hosts[id]);
  }

  ASSERT_EQ(run.Wait("learner", 150), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1", "eval"}) {
    EXPECT_EQ(run.Wait(name, 30), 0) << name << "\n" << run.Log(name);
  }
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.back().at("steps"), "4000");

  // both remote actors' chunks reached the learner, none lost on the bridge and none rejected
  // (the copies hash as the learner's config); a loaded machine may drop a datagram or two
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  int64_t steps = 0;
  for (const char* id : {"0", "1"}) {
    EXPECT_GT(Column(transport, id, "chunks"), 10) << "actor " << id;
    EXPECT_LE(Column(transport, id, "lost"), 2) << "actor " << id;
    EXPECT_EQ(Column(transport, id, "rejected_config"), 0) << "actor " << id;
    steps += Column(transport, id, "steps");
  }
  EXPECT_GE(steps, 4000);
  // and the eval actor on the learner's host evaluated the run's grid
  EXPECT_FALSE(ReadCsv(run.run_dir() + "/eval.csv").empty());
}

}  // namespace
}  // namespace cher::testing
