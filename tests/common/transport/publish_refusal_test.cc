// A send the system refuses is counted and dropped, not a crash (issue: one refused datagram used
// to end a run): LcmTransport under an nftables rule that refuses a share of the namespace's
// outgoing multicast, the refusal limit, and RefusalReport's bounded-rate lines.
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/lcm_transport.h"
#include "common/transport/refusal_report.h"
#include "common/util/check.h"
#include "tests/common/transport/private_network.h"

namespace cher::transport {
namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";

// An nftables rule on the output hook refusing `percent` % of the multicast datagrams this
// namespace sends (what a host firewall or a full send queue does: sendmsg fails with EPERM).
bool RefuseSends(int percent, FILE* report) {
  const std::string rules =
      testing::WireFaultCommand("cher_test", testing::WireFault::kRefuseSends, percent);
  if (std::system(rules.c_str()) == 0) return true;
  std::fprintf(report, "could not add the rule (Debian's nftables): %s", rules.c_str());
  return false;
}

// 4 000 publishes on two channels with 5 % refused: every one either arrives or is counted, the
// count near 5 %, and Publish never throws. The publisher waits for its receiver to catch up every
// 20 sends: LCM's reading thread shares the two cores with whatever else runs, and a publisher
// that races ahead of it overflows the socket's buffer (UdpRcvbufErrors), a loss that is neither
// a refusal nor this test's subject.
int FivePercentRefused(FILE* report) {
  if (!testing::LoopbackMulticast(report) || !RefuseSends(5, report)) return 3;
  try {
    LcmTransport dut(kUrl);
    int received = 0;
    dut.Subscribe(
        "CHER/r/.*", [&](const std::string&, std::span<const uint8_t>) { ++received; },
        SubscribeOptions{0});
    constexpr int kSends = 4000;
    for (int i = 0; i < kSends; ++i) {
      dut.Publish(i % 4 == 0 ? "CHER/r/WEIGHTS" : "CHER/r/TRANSITIONS",
                  std::vector<uint8_t>(i % 4 == 0 ? 20000 : 500, 1));
      if (i % 20 == 19) {
        // caught up when every send so far arrived or was counted; one that did neither leaves
        // the count short and the check below fails after the wait
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
        while (received + dut.refusals().total < i + 1 &&
               std::chrono::steady_clock::now() < deadline) {
          dut.HandleTimeout(10);
        }
      }
    }
    for (int idle = 0; idle < 5;) idle = dut.HandleTimeout(100) ? 0 : idle + 1;
    const PublishRefusals r = dut.refusals();
    const int64_t weights = r.by_stream.count("WEIGHTS") ? r.by_stream.at("WEIGHTS") : 0;
    const int64_t chunks = r.by_stream.count("TRANSITIONS") ? r.by_stream.at("TRANSITIONS") : 0;
    std::fprintf(report, "refused %lld (WEIGHTS %lld, TRANSITIONS %lld), received %d, errno %d",
                 static_cast<long long>(r.total), static_cast<long long>(weights),
                 static_cast<long long>(chunks), received, r.last_errno);
    if (r.total + received != kSends) return 10;  // a send neither arrived nor was counted
    if (weights + chunks != r.total || r.by_stream.size() != 2) return 11;
    if (r.total < 120 || r.total > 300) return 12;  // 5 % of 4 000 is 200 (σ ≈ 14)
    if (r.last_errno != EPERM) return 13;
  } catch (const std::exception& e) {
    std::fprintf(report, "threw: %s", e.what());
    return 6;
  }
  return 0;
}

TEST(PublishRefusalTest, ARefusedSendIsCountedAndDroppedAndThePublisherGoesOn) {
  const auto [status, report] = testing::InPrivateNetwork(&FivePercentRefused);
  if (status == testing::kNoNamespace) GTEST_SKIP() << report;
  EXPECT_EQ(status, 0) << report;
  std::cout << "5 % refused: " << report << "\n";
}

// Every send refused: Publish goes on below the limit and throws once it is passed, naming the
// time, the channel and the errno; one send getting through starts the clock again.
int EverySendRefused(FILE* report) {
  if (!testing::LoopbackMulticast(report)) return 3;
  try {
    LcmTransport dut(kUrl);  // opened while its self test can pass, then cut off
    if (!RefuseSends(100, report)) return 3;
    dut.SetRefusalLimit(0.3);
    const std::vector<uint8_t> bytes(100, 1);
    for (int i = 0; i < 5; ++i) dut.Publish("CHER/r/HEARTBEAT", bytes);  // within the limit
    if (dut.refusals().total != 5) return 10;
    usleep(350000);
    try {
      dut.Publish("CHER/r/HEARTBEAT", bytes);
      std::fprintf(report, "no throw after the limit");
      return 11;
    } catch (const Error& e) {
      const std::string what = e.what();
      std::fprintf(report, "%s", what.c_str());
      for (const char* part : {"has been refused for", "CHER/r/HEARTBEAT", "errno 1",
                               "Operation not permitted", "6 refused"}) {
        if (what.find(part) == std::string::npos) return 12;
      }
    }
    // the rule lifted: a send gets out, and the clock starts again
    if (std::system(testing::LiftWireFaultCommand("cher_test").c_str()) != 0) return 3;
    dut.Publish("CHER/r/HEARTBEAT", bytes);
    if (!RefuseSends(100, report)) return 3;
    dut.Publish("CHER/r/HEARTBEAT", bytes);  // refused again, but only just
    if (dut.refusals().total != 7) return 13;
  } catch (const std::exception& e) {
    std::fprintf(report, "threw: %s", e.what());
    return 6;
  }
  return 0;
}

TEST(PublishRefusalTest, OnlyRefusalsPastTheLimitStopThePublisherNamingTheErrno) {
  const auto [status, report] = testing::InPrivateNetwork(&EverySendRefused);
  if (status == testing::kNoNamespace) GTEST_SKIP() << report;
  EXPECT_EQ(status, 0) << report;
}

// A host whose multicast is refused from the start: LCM's self test fails (its datagram to itself
// does not come back) and LCM 1.3.1 would then abort in its first handleTimeout on a descriptor
// of -1; the transport says so when it is made instead.
int RefusedFromTheStart(FILE* report) {
  if (!testing::LoopbackMulticast(report) || !RefuseSends(100, report)) return 3;
  try {
    LcmTransport dut(kUrl);
    std::fprintf(report, "opened although its self test cannot pass");
    return 10;
  } catch (const Error& e) {
    std::fprintf(report, "%s", e.what());
    return std::string(e.what()).find("self test") == std::string::npos ? 11 : 0;
  }
}

TEST(PublishRefusalTest, AHostRefusedFromTheStartIsToldAtOpenNotAborted) {
  const auto [status, report] = testing::InPrivateNetwork(&RefusedFromTheStart);
  if (status == testing::kNoNamespace) GTEST_SKIP() << report;
  EXPECT_EQ(status, 0) << report;
}

TEST(PublishRefusalTest, TheReportSaysWhatWasRefusedAtMostOncePerPeriod) {
  using Clock = RefusalReport::Clock;
  RefusalReport report(10.0);
  const Clock::time_point t0 = Clock::now();
  PublishRefusals r;
  EXPECT_FALSE(report.Poll(r, t0));  // nothing refused, nothing said
  r.total = 3;
  r.by_stream = {{"WEIGHTS", 2}, {"EPISODES", 1}};
  r.last_errno = EPERM;
  const auto first = report.Poll(r, t0);
  ASSERT_TRUE(first);
  EXPECT_EQ(*first,
            "LCM refused 3 sends: WEIGHTS 2, EPISODES 1 (last: errno 1, Operation not permitted); "
            "each is lost like a dropped datagram, and the run goes on");
  r.total = 40;
  r.by_stream = {{"WEIGHTS", 2}, {"EPISODES", 38}};
  EXPECT_FALSE(report.Poll(r, t0 + std::chrono::seconds(9)));  // within the period
  const auto second = report.Poll(r, t0 + std::chrono::seconds(12));
  ASSERT_TRUE(second);
  EXPECT_EQ(second->rfind("LCM refused 37 sends in the last 12 s: EPISODES 37 (last", 0), 0u)
      << *second;
  EXPECT_FALSE(report.Poll(r, t0 + std::chrono::seconds(60)));  // nothing more refused
  EXPECT_EQ(RefusalReport::Totals(r).value_or(""),
            "LCM refused 40 sends in all: EPISODES 38, WEIGHTS 2 (last: errno 1, Operation not "
            "permitted)");
  EXPECT_FALSE(RefusalReport::Totals(PublishRefusals{}));
  EXPECT_THROW(RefusalReport(0.0), Error);
}

}  // namespace
}  // namespace cher::transport
