// What a real network does to a run, injected with Debian's nftables inside this test's private
// network namespace (tests/netns_run.sh): loss in the network (an input-hook drop), datagrams
// sent twice (an output-hook dup), sends the system refuses (an output-hook drop, which sendmsg
// sees as EPERM) and a host whose every send is refused. Each case runs the real learner and
// actors and asserts what is counted and what goes on (docs/RELIABILITY.md).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "tests/common/transport/private_network.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

// Adds, for the test's life, an nftables rule doing `fault` to `percent` % of the namespace's
// multicast datagrams (every one at 100); removed again at the end.
class WireFaultRule {
 public:
  WireFaultRule(transport::testing::WireFault fault, int percent)
      : ok_(std::system(
                transport::testing::WireFaultCommand("cher_faults", fault, percent).c_str()) == 0) {
  }
  ~WireFaultRule() {
    if (ok_) std::system(transport::testing::LiftWireFaultCommand("cher_faults").c_str());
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

// A small run whose actors send a chunk every 10 steps: enough chunks in a short run (400 in
// 4 000 steps) to measure a share of them to a percent or two. One evaluation, at the end, of one
// episode per target: a lost episode is played again after 10 s, and at 20 % loss most
// evaluations of the usual 6 episodes lose one.
std::string FineChunkedConfig(int64_t steps, uint64_t seed) {
  std::string toml = SmallPointMazeConfig(steps, seed);
  auto replace = [&](const std::string& from, const std::string& to) {
    ASSERT_NE(toml.find(from), std::string::npos) << from;
    toml.replace(toml.find(from), from.size(), to);
  };
  replace("learner_timeout_s = 20", "learner_timeout_s = 20\nchunk_steps = 10");
  replace("every_steps = 1000\nepisodes = 2",
          "every_steps = " + std::to_string(steps) + "\nepisodes = 1");
  return toml;
}

// Starts the learner, both training actors and the eval actor, and waits for all to end with 0.
void RunToTheEnd(TestRun& run) {
  for (const char* name : {"learner", "actor0", "actor1", "eval"}) run.Start(name);
  ASSERT_EQ(run.Wait("learner", 180), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1", "eval"}) {
    EXPECT_EQ(run.Wait(name, 30), 0) << run.Log(name);
  }
}

// Four binomial standard deviations of a share `p` measured on `n` draws: the bound a counted
// share keeps from the injected one but once in 15 000 runs.
double FourSigma(double p, int64_t n) {
  return 4.0 * std::sqrt(p * (1.0 - p) / static_cast<double>(std::max<int64_t>(n, 1)));
}

class WireLossTest : public ::testing::TestWithParam<int> {};

// Loss in the network (an input-hook rule drops a share of the multicast datagrams arriving, the
// senders unaware): the run finishes, every process ends with 0, and the learner counts each
// lost chunk against its actor, the counted share within four σ of the injected one.
TEST_P(WireLossTest, TheRunFinishesAndCountsItsLostChunksAsInjected) {
  const int percent = GetParam();
  const WireFaultRule loss(transport::testing::WireFault::kLoseArrivals, percent);
  ASSERT_TRUE(loss.ok()) << "nft could not add the rule (Debian's nftables)";
  TestRun run(FineChunkedConfig(4000, 7));
  ASSERT_NO_FATAL_FAILURE(RunToTheEnd(run));
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.back().at("steps"), "4000");
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  int64_t chunks = 0, lost = 0;
  for (const char* id : {"0", "1"}) {
    chunks += Column(transport, id, "chunks");
    lost += Column(transport, id, "lost");
    EXPECT_EQ(Column(transport, id, "duplicates"), 0);
  }
  const int64_t sent = chunks + lost;
  const double share = static_cast<double>(lost) / static_cast<double>(sent);
  const double injected = percent / 100.0;
  EXPECT_NEAR(share, injected, FourSigma(injected, sent)) << lost << " of " << sent << " lost";
  std::cout << percent << " % lost in the network: " << lost << " of " << sent
            << " chunks counted lost (" << 100.0 * share << " %)\n";
  EXPECT_FALSE(ReadCsv(run.run_dir() + "/eval.csv").empty());
}

INSTANTIATE_TEST_SUITE_P(OneFiveAndTwentyPercent, WireLossTest, ::testing::Values(1, 5, 20));

// Datagrams sent twice (an output-hook dup rule): each second copy of a chunk is counted as a
// duplicate and not ingested, so the learner's steps are the actors' steps once.
TEST(NetworkFaultTest, DuplicatedChunksAreCountedAndIngestedOnce) {
  const WireFaultRule dup(transport::testing::WireFault::kDuplicateSends, 10);
  ASSERT_TRUE(dup.ok()) << "nft could not add the rule (Debian's nftables)";
  TestRun run(FineChunkedConfig(4000, 8));
  ASSERT_NO_FATAL_FAILURE(RunToTheEnd(run));
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  int64_t chunks = 0, duplicates = 0, steps = 0;
  for (const char* id : {"0", "1"}) {
    chunks += Column(transport, id, "chunks");
    duplicates += Column(transport, id, "duplicates");
    steps += Column(transport, id, "steps");
    EXPECT_EQ(Column(transport, id, "lost"), 0);
  }
  EXPECT_EQ(steps, 10 * chunks);  // a chunk's steps counted once, whatever its copies
  const double share = static_cast<double>(duplicates) / static_cast<double>(chunks);
  EXPECT_NEAR(share, 0.10, FourSigma(0.10, chunks)) << duplicates << " of " << chunks;
  std::cout << "10 % sent twice: " << duplicates << " duplicates of " << chunks << " chunks\n";
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.back().at("steps"), "4000");
}

class RefusedSendsTest : public ::testing::TestWithParam<int> {};

// Sends the system refuses (an output-hook rule: sendmsg fails with EPERM): the run finishes and
// every refused chunk is counted against its actor. The run is long enough for about 12 refused
// chunks or more (a chunk every 10 steps), so that at 1 % one that refused none would not pass.
TEST_P(RefusedSendsTest, TheRunFinishesAndCountsEveryLostChunk) {
  const int percent = GetParam();
  const int64_t steps = std::max<int64_t>(4000, 12000 / percent);
  const WireFaultRule refused(transport::testing::WireFault::kRefuseSends, percent);
  ASSERT_TRUE(refused.ok()) << "nft could not add the rule (Debian's nftables)";
  TestRun run(FineChunkedConfig(steps, 5));
  ASSERT_NO_FATAL_FAILURE(RunToTheEnd(run));
  // the learner went on past its refused sends, said so at a bounded rate, and counted them
  const std::string learner = run.Log("learner");
  EXPECT_NE(learner.find("LCM refused "), std::string::npos) << learner;
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.back().at("steps"), std::to_string(steps));
  EXPECT_GT(std::stoll(progress.back().at("publish_refused")), 0);
  EXPECT_GT(RefusedIn(learner, "WEIGHTS") + RefusedIn(learner, "CONTROL"), 0) << learner;
  // an actor's refused chunk is lost to the learner like one dropped on the wire, and counted
  // against that actor: every one but those of the tail it made after the last chunk the learner
  // took (no later seq shows their gap; the actor's exit line gives its steps, 10 a chunk)
  const CsvRows transport = ReadCsv(run.run_dir() + "/transport.csv");
  int64_t refused_chunks = 0;
  for (const char* id : {"0", "1"}) {
    const std::string log = run.Log(std::string("actor") + id);
    const int64_t refused_here = RefusedIn(log, "TRANSITIONS");
    const int64_t lost = Column(transport, id, "lost");
    std::smatch exit_line;
    ASSERT_TRUE(std::regex_search(log, exit_line, std::regex("exit 0: ([0-9]+) steps"))) << log;
    const int64_t made = std::stoll(exit_line.str(1)) / 10;
    const int64_t tail = made - (Column(transport, id, "chunks") + lost);
    EXPECT_GE(tail, 0) << "actor " << id << "\n" << log;
    EXPECT_LE(lost, refused_here) << "actor " << id << "\n" << log;
    EXPECT_GE(lost, refused_here - tail) << "actor " << id << ", tail " << tail << "\n" << log;
    refused_chunks += refused_here;
  }
  EXPECT_GT(refused_chunks, 0);
  std::cout << percent << " % of sends refused: " << refused_chunks << " of " << steps / 10
            << " chunks refused; the learner's refusals: " << progress.back().at("publish_refused")
            << "\n";
  // the run's evaluations came through the refused sends too
  EXPECT_FALSE(ReadCsv(run.run_dir() + "/eval.csv").empty());
}

INSTANTIATE_TEST_SUITE_P(OneAndFivePercent, RefusedSendsTest, ::testing::Values(1, 5));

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
  const WireFaultRule refused(transport::testing::WireFault::kRefuseSends, 100);
  ASSERT_TRUE(refused.ok()) << "nft could not add the rule (Debian's nftables)";
  EXPECT_EQ(run.Wait("learner", 30), 1) << run.Log("learner");
  const std::string learner = run.Log("learner");
  EXPECT_NE(learner.find("has been refused for"), std::string::npos) << learner;
  EXPECT_NE(learner.find("errno 1, Operation not permitted"), std::string::npos) << learner;
  EXPECT_NE(run.Wait("actor0", 30), 0) << run.Log("actor0");
}

}  // namespace
}  // namespace cher::testing
