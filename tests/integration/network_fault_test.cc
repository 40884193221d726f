// What a real network does to a run, injected with Debian's nftables inside this test's private
// network namespace (tests/netns_run.sh): sends the system refuses (an output-hook drop, which
// sendmsg sees as EPERM) and a host whose every send is refused. Each case runs the real learner
// and actors to their end and asserts what is counted and what goes on (docs/RELIABILITY.md).
#include <cstdlib>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "tests/common/transport/private_network.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

// Adds, for the test's life, an output rule refusing `percent` % of the namespace's multicast
// datagrams (every one at 100); removed again at the end.
class RefusedSends {
 public:
  explicit RefusedSends(int percent)
      : ok_(std::system(
                transport::testing::RefuseMulticastCommand("cher_faults", percent).c_str()) == 0) {}
  ~RefusedSends() {
    if (ok_) std::system("nft delete table inet cher_faults");
  }
  bool ok() const { return ok_; }

 private:
  bool ok_ = false;
};

// The count an "LCM refused N sends in all: …" line gives `stream` (0 when none was refused).
int64_t RefusedIn(const std::string& log, const std::string& stream) {
  std::smatch line;
  if (!std::regex_search(log, line, std::regex("LCM refused [0-9]+ sends? in all: [^\n]*"))) {
    return 0;
  }
  std::smatch count;
  const std::string text = line.str(0);
  if (!std::regex_search(text, count, std::regex(stream + " ([0-9]+)"))) return 0;
  return std::stoll(count.str(1));
}

int64_t Column(const CsvRows& rows, const std::string& actor, const std::string& column) {
  int64_t sum = 0;
  for (const auto& row : rows) {
    if (row.at("actor") == actor) sum += std::stoll(row.at(column));
  }
  return sum;
}

TEST(NetworkFaultTest, WithFivePercentOfSendsRefusedTheRunFinishesAndCountsEveryLostChunk) {
  const RefusedSends refused(5);
  ASSERT_TRUE(refused.ok()) << "nft could not add the rule (Debian's nftables)";
  TestRun run(SmallPointMazeConfig(6000, 5));
  for (const char* name : {"learner", "actor0", "actor1", "eval"}) run.Start(name);
  ASSERT_EQ(run.Wait("learner", 180), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1", "eval"}) {
    EXPECT_EQ(run.Wait(name, 30), 0) << run.Log(name);
  }
  // the learner went on past its refused sends, said so at a bounded rate, and counted them
  const std::string learner = run.Log("learner");
  EXPECT_NE(learner.find("LCM refused "), std::string::npos) << learner;
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.back().at("steps"), "6000");
  EXPECT_GT(std::stoll(progress.back().at("publish_refused")), 0);
  EXPECT_GT(RefusedIn(learner, "WEIGHTS") + RefusedIn(learner, "CONTROL"), 0) << learner;
  // an actor's refused chunk is lost to the learner like one dropped on the wire, and counted
  // against that actor: every one but those after its last chunk that got through (no later
  // seq shows the gap)
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  int64_t refused_chunks = 0;
  for (const char* id : {"0", "1"}) {
    const std::string log = run.Log(std::string("actor") + id);
    const int64_t refused_here = RefusedIn(log, "TRANSITIONS");
    const int64_t lost = Column(transport, id, "lost");
    EXPECT_LE(lost, refused_here) << "actor " << id << "\n" << log;
    EXPECT_GE(lost, refused_here - 2) << "actor " << id << "\n" << log;
    refused_chunks += refused_here;
  }
  EXPECT_GT(refused_chunks, 0);
  // the run's evaluations came through the refused sends too
  EXPECT_FALSE(ReadCsv(run.run_dir() + "/eval.csv").empty());
}

TEST(NetworkFaultTest, AHostWhoseEverySendIsRefusedStopsAfterTheLimitSayingWhy) {
  std::string toml = SmallPointMazeConfig(100000000, 6);
  const std::string timeout = "learner_timeout_s = 20";
  ASSERT_NE(toml.find(timeout), std::string::npos);
  toml.replace(toml.find(timeout), timeout.size(), "learner_timeout_s = 3");
  TestRun run(toml);
  run.Start("learner");
  run.Start("actor0");
  ASSERT_TRUE(run.WaitFor([&] { return ReadCsv(run.run_dir() + "/progress.csv").size() >= 2; }, 60))
      << run.Log("learner");
  // the host cut off: nothing either sends gets out any more. After actor.learner_timeout_s of
  // nothing but refusals each stops, the learner with exit 1 naming the errno (the actor on its
  // own refusals or on the learner it no longer hears, whichever comes first)
  const RefusedSends refused(100);
  ASSERT_TRUE(refused.ok()) << "nft could not add the rule (Debian's nftables)";
  EXPECT_EQ(run.Wait("learner", 30), 1) << run.Log("learner");
  const std::string learner = run.Log("learner");
  EXPECT_NE(learner.find("has been refused for"), std::string::npos) << learner;
  EXPECT_NE(learner.find("errno 1, Operation not permitted"), std::string::npos) << learner;
  EXPECT_NE(run.Wait("actor0", 30), 0) << run.Log("actor0");
}

}  // namespace
}  // namespace cher::testing
