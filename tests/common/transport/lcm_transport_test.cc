// Tests common/transport/lcm_transport.cc: the transport seam over real LCM (memq:// and, inside
// a private network namespace, udpm:// on loopback).
#include "common/transport/lcm_transport.h"

#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/util/check.h"
#include "tests/common/transport/private_network.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

using testing::kRunId;

std::vector<uint8_t> Bytes(std::initializer_list<uint8_t> b) { return b; }

TEST(LcmTransportTest, NormalizeAddsReceiveBufferToUdpmOnly) {
  EXPECT_EQ(NormalizeLcmUrl("udpm://239.255.76.67:7667?ttl=0"),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608");
  EXPECT_EQ(NormalizeLcmUrl("udpm://239.255.76.67:7667"),
            "udpm://239.255.76.67:7667?recv_buf_size=8388608");
  EXPECT_EQ(NormalizeLcmUrl("udpm://239.255.76.67:7667?"),
            "udpm://239.255.76.67:7667?recv_buf_size=8388608");
  EXPECT_EQ(NormalizeLcmUrl("udpm://239.255.76.67:7667?recv_buf_size=1000&ttl=0"),
            "udpm://239.255.76.67:7667?recv_buf_size=1000&ttl=0");
  EXPECT_EQ(NormalizeLcmUrl("memq://"), "memq://");
  EXPECT_EQ(NormalizeLcmUrl("file:///tmp/x.lcm?mode=w"), "file:///tmp/x.lcm?mode=w");
}

TEST(LcmTransportTest, TheTtlIsReadFromTheUrlAndLcmsDefaultIsZero) {
  EXPECT_EQ(UrlTtl("udpm://239.255.76.67:7667"), 0);
  EXPECT_EQ(UrlTtl("memq://"), 0);
  EXPECT_EQ(UrlTtl("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"), 0);
  EXPECT_EQ(UrlTtl("udpm://239.255.76.67:7667?recv_buf_size=8388608&ttl=1"), 1);
  for (const char* wrong : {"udpm://239.255.76.67:7667?ttl=256",
                            "udpm://239.255.76.67:7667?ttl=", "udpm://239.255.76.67:7667?ttl=1x"}) {
    EXPECT_THROW(UrlTtl(wrong), Error) << wrong;
  }
}

TEST(LcmTransportTest, DeliversBytesAndTimesOut) {
  LcmTransport dut("memq://");
  EXPECT_EQ(dut.url(), "memq://");
  std::vector<std::pair<std::string, std::vector<uint8_t>>> got;
  dut.Subscribe("CHER/a/.*", [&got](const std::string& channel, std::span<const uint8_t> b) {
    got.emplace_back(channel, std::vector<uint8_t>(b.begin(), b.end()));
  });
  EXPECT_FALSE(dut.HandleTimeout(0));
  dut.Publish("CHER/a/METRICS", Bytes({1, 2, 3}));
  dut.Publish("CHER/b/METRICS", Bytes({4}));  // another run: not subscribed
  dut.Publish("CHER/a/WEIGHTS", Bytes({}));
  while (dut.HandleTimeout(0)) {
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].first, "CHER/a/METRICS");
  EXPECT_EQ(got[0].second, Bytes({1, 2, 3}));
  EXPECT_EQ(got[1].first, "CHER/a/WEIGHTS");
  EXPECT_TRUE(got[1].second.empty());
}

TEST(LcmTransportTest, HandlerExceptionSurfacesAfterDispatch) {
  LcmTransport dut("memq://");
  int second_handler_calls = 0;
  dut.Subscribe("X", [](const std::string&, std::span<const uint8_t>) {
    throw std::invalid_argument("handler failed on purpose");
  });
  dut.Subscribe("X", [&](const std::string&, std::span<const uint8_t>) { ++second_handler_calls; });
  dut.Publish("X", Bytes({1}));
  EXPECT_THROW(
      {
        try {
          dut.HandleTimeout(1000);
        } catch (const std::invalid_argument& e) {
          EXPECT_STREQ(e.what(), "handler failed on purpose");
          throw;
        }
      },
      std::invalid_argument);
  // the other handler of the same message still ran, and the transport keeps working
  EXPECT_EQ(second_handler_calls, 1);
  dut.Publish("X", Bytes({2}));
  EXPECT_THROW(dut.HandleTimeout(1000), std::invalid_argument);
  EXPECT_EQ(second_handler_calls, 2);
  EXPECT_FALSE(dut.HandleTimeout(0));
}

TEST(LcmTransportTest, LaterHandlerErrorsOfOneDispatchAreCounted) {
  LcmTransport dut("memq://");
  for (int i = 0; i < 3; ++i) {
    dut.Subscribe("X", [i](const std::string&, std::span<const uint8_t>) {
      throw cher::Error("handler " + std::to_string(i));
    });
  }
  dut.Publish("X", Bytes({1}));
  try {
    dut.HandleTimeout(1000);
    FAIL() << "no handler error surfaced";
  } catch (const cher::Error& e) {
    EXPECT_STREQ(e.what(), "handler 0");
  }
  EXPECT_EQ(dut.suppressed_handler_errors(), 2);
}

TEST(LcmTransportTest, UnsubscribeInsideAHandlerIsRefusedNotACrash) {
  LcmTransport dut("memq://");
  SubscriptionId id = 0;
  id = dut.Subscribe("X",
                     [&](const std::string&, std::span<const uint8_t>) { dut.Unsubscribe(id); });
  dut.Publish("X", Bytes({1}));
  EXPECT_THROW(dut.HandleTimeout(1000), cher::Error);
  dut.Unsubscribe(id);
  dut.Publish("X", Bytes({1}));
  EXPECT_FALSE(dut.HandleTimeout(10));
}

TEST(LcmTransportTest, UnsubscribeStopsDelivery) {
  LcmTransport dut("memq://");
  int calls = 0;
  const SubscriptionId id =
      dut.Subscribe("X", [&calls](const std::string&, std::span<const uint8_t>) { ++calls; });
  dut.Publish("X", Bytes({1}));
  EXPECT_TRUE(dut.HandleTimeout(1000));
  dut.Unsubscribe(id);
  dut.Unsubscribe(id);  // unknown ids are ignored
  dut.Publish("X", Bytes({1}));
  dut.HandleTimeout(10);
  EXPECT_EQ(calls, 1);
}

TEST(LcmTransportTest, RejectsBadArguments) {
  LcmTransport dut("memq://");
  EXPECT_THROW(dut.Subscribe("X", nullptr), cher::Error);
  EXPECT_THROW(dut.Subscribe(
                   "X", [](const std::string&, std::span<const uint8_t>) {}, SubscribeOptions{-1}),
               cher::Error);
  EXPECT_THROW(dut.HandleTimeout(-1), cher::Error);
}

TEST(LcmTransportTest, UnknownProviderGivesAClearError) {
  try {
    LcmTransport dut("bogus://nowhere");
    FAIL() << "LCM opened a bogus URL";
  } catch (const cher::Error& e) {
    EXPECT_NE(std::string(e.what()).find("LCM could not open 'bogus://nowhere'"), std::string::npos)
        << e.what();
  }
}

/// In a namespace with no multicast route: udpm must fail, naming the route to add. With lo up
/// and the route added: a heartbeat must travel over udpm on loopback.
int UdpmWithAndWithoutRoute(FILE* report) {
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  try {
    LcmTransport dut(url);
    std::fprintf(report, "udpm opened without a multicast route");
    return 1;
  } catch (const cher::Error& e) {
    if (std::string(e.what()).find("ip route add 224.0.0.0/4 dev lo") == std::string::npos) {
      std::fprintf(report, "unclear error: %s", e.what());
      return 2;
    }
  }
  if (!testing::LoopbackMulticast(report)) return 3;
  try {
    LcmTransport dut(url);
    if (dut.url() != url + "&recv_buf_size=8388608") {
      std::fprintf(report, "url %s", dut.url().c_str());
      return 4;
    }
    Rng rng(3);
    const Heartbeat sent = testing::RandomHeartbeat(rng);
    const std::string channel = ChannelName(kRunId, Stream::kHeartbeat);
    std::vector<Heartbeat> got;
    dut.Subscribe(channel, [&got](const std::string&, std::span<const uint8_t> bytes) {
      auto decoded = Decode<Heartbeat>(bytes, testing::TestExpectations());
      if (decoded.ok()) got.push_back(decoded.value());
    });
    dut.Publish(channel, Encode(sent));
    for (int i = 0; i < 20 && got.empty(); ++i) dut.HandleTimeout(100);
    if (got.size() != 1 || !(got[0] == sent)) {
      std::fprintf(report, "heartbeat over udpm: received %zu", got.size());
      return 5;
    }
  } catch (const std::exception& e) {
    std::fprintf(report, "udpm with a route failed: %s", e.what());
    return 6;
  }
  return 0;
}

TEST(LcmTransportTest, UdpmNeedsAMulticastRouteAndSaysSo) {
  const auto [status, report] = testing::InPrivateNetwork(&UdpmWithAndWithoutRoute);
  if (status == testing::kNoNamespace) GTEST_SKIP() << report;
  EXPECT_EQ(status, 0) << report;
}

/// Publishes more messages than LCM's default queue holds before handling any, on a default and
/// an unlimited subscription of the same channel, and reports both counts.
int QueueCapacityOverUdpm(FILE* report) {
  if (!testing::LoopbackMulticast(report)) return 3;
  try {
    LcmTransport dut("udpm://239.255.76.67:7667?ttl=0");
    int bounded = 0, unlimited = 0;
    dut.Subscribe("Q", [&bounded](const std::string&, std::span<const uint8_t>) { ++bounded; });
    dut.Subscribe(
        "Q", [&unlimited](const std::string&, std::span<const uint8_t>) { ++unlimited; },
        SubscribeOptions{0});
    for (int i = 0; i < 100; ++i) dut.Publish("Q", std::vector<uint8_t>(100, 7));
    usleep(300000);  // let LCM's receive thread queue everything
    while (dut.HandleTimeout(50)) {
    }
    std::fprintf(report, "bounded=%d unlimited=%d", bounded, unlimited);
    // LCM 1.3.1 holds one message more than the capacity it is given before it drops
    return (unlimited == 100 && bounded <= kLcmDefaultQueueCapacity + 1) ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(report, "%s", e.what());
    return 6;
  }
}

TEST(LcmTransportTest, UnlimitedQueueKeepsWhatTheDefaultQueueDrops) {
  const auto [status, report] = testing::InPrivateNetwork(&QueueCapacityOverUdpm);
  if (status == testing::kNoNamespace) GTEST_SKIP() << report;
  EXPECT_EQ(status, 0) << report;
  std::cout << "udpm queue: " << report << "\n";
}

}  // namespace
}  // namespace cher::transport
