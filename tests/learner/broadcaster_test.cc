// Tests learner/broadcaster.cc: what the learner publishes, received over memq:// by a listener
// and decoded as an actor or an observer would.
#include "learner/broadcaster.h"

#include <chrono>
#include <map>

#include <gtest/gtest.h>

#include "common/transport/weights.h"
#include "support/memq_bus.h"
#include "tests/learner/test_chunk.h"

namespace cher::learner {
namespace {

namespace t = cher::transport;

class BroadcasterTest : public ::testing::Test {
 protected:
  BroadcasterTest() {
    t::SubscribeOptions everything;
    everything.queue_capacity = 0;  // a version of frame-sized fragments is hundreds of messages
    listener_->Subscribe(
        ".*",
        [this](const std::string& channel, std::span<const uint8_t> bytes) {
          received_[channel].emplace_back(bytes.begin(), bytes.end());
        },
        everything);
  }
  // what the listener has on `stream`, once `count` messages are there (or 2 s have passed)
  const std::vector<std::vector<uint8_t>>& Received(t::Stream stream, size_t count) {
    const std::string channel = t::ChannelName(config_.run.run_id, stream);
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (received_[channel].size() < count && std::chrono::steady_clock::now() < give_up) {
      listener_->HandleTimeout(10);
    }
    return received_[channel];
  }
  template <typename Plain>
  Plain DecodeOne(t::Stream stream) {
    const auto& messages = Received(stream, 1);
    EXPECT_EQ(messages.size(), 1u);
    t::Expectations expect;
    expect.run_id = config_.run.run_id;
    auto decoded = t::Decode<Plain>(messages.at(0), expect);
    EXPECT_TRUE(decoded.ok()) << decoded.error().message;
    return std::move(decoded).value();
  }

  const config::RunConfig config_ = testing::PointTaskConfig();
  support::MemqBus bus_;
  std::unique_ptr<t::Transport> learner_side_ = bus_.NewEndpoint();
  std::unique_ptr<t::Transport> listener_ = bus_.NewEndpoint();
  std::map<std::string, std::vector<std::vector<uint8_t>>> received_;
};

TEST_F(BroadcasterTest, AWeightsVersionArrivesWholeNumberedAndStampedAndIsResent) {
  const int64_t hash = config::ConfigHash(config_);
  WeightsVersion weights;
  weights.net_names = {"worker_actor"};
  weights.net_params = {std::vector<float>(40000)};  // several fragments
  for (size_t i = 0; i < weights.net_params[0].size(); ++i) weights.net_params[0][i] = 0.5f * i;
  Broadcaster dut(config_, /*incarnation=*/77, hash, learner_side_.get(), weights);
  EXPECT_EQ(dut.fragment_payload(), t::kMaxFragmentPayload);  // on one host: 60 KB datagrams
  EXPECT_EQ(dut.resend_copies(), 1);
  EXPECT_EQ(dut.PublishWeights(weights, /*learner_steps=*/123), 1);
  WeightsVersion numbered = weights;
  numbered.version = 1;
  const size_t fragments = t::SplitWeights(numbered, config_.run.run_id, 0).size();
  ASSERT_GT(fragments, 1u);

  t::WeightsReassembler reassembler(t::WeightsReassembler::Options{});
  std::optional<WeightsVersion> whole;
  t::Expectations expect;
  expect.run_id = config_.run.run_id;
  for (const auto& bytes : Received(t::Stream::kWeights, fragments)) {
    auto fragment = t::Decode<WeightsFragment>(bytes, expect);
    ASSERT_TRUE(fragment.ok()) << fragment.error().message;
    if (auto version = reassembler.Add(fragment.value())) whole = std::move(version);
  }
  ASSERT_TRUE(whole.has_value());
  EXPECT_EQ(whole->version, 1);
  EXPECT_EQ(whole->learner_incarnation, 77);
  EXPECT_EQ(whole->learner_steps, 123);
  EXPECT_EQ(whole->config_hash, hash);
  EXPECT_EQ(whole->net_params, weights.net_params);

  dut.ResendWeights();
  EXPECT_EQ(Received(t::Stream::kWeights, 2 * fragments).size(), 2 * fragments);
  EXPECT_EQ(dut.PublishWeights(weights, 200), 2);
  EXPECT_EQ(dut.version(), 2);
}

// On a LAN (ttl=1) every weights datagram fits one Ethernet frame, and each resend sends three
// copies back to back: an actor whose link loses a different tenth of every copy still completes
// the version from them, where no single copy would have given it.
TEST_F(BroadcasterTest, OnALanEachFragmentFitsAFrameAndResendCopiesFillEachOthersHoles) {
  config::RunConfig lan = config_;
  lan.run.lcm_url = "udpm://239.255.76.67:7667?ttl=1";
  WeightsVersion weights;
  weights.net_names = {"worker_actor", "manager_actor"};
  weights.net_params = {std::vector<float>(70000, 0.25f), std::vector<float>(30000, -2.0f)};
  Broadcaster dut(lan, 77, config::ConfigHash(lan), learner_side_.get(), weights);
  EXPECT_EQ(dut.resend_copies(), 3);
  ASSERT_EQ(dut.fragments_per_version(),
            (400000 + dut.fragment_payload() - 1) / dut.fragment_payload());
  ASSERT_GT(dut.fragments_per_version(), 300);
  dut.PublishWeights(weights, 10);
  const auto count = static_cast<size_t>(dut.fragments_per_version());
  const std::string channel = t::ChannelName(lan.run.run_id, t::Stream::kWeights);
  const auto& first = Received(t::Stream::kWeights, count);
  ASSERT_EQ(first.size(), count);
  for (const auto& bytes : first) {
    // LCM's 8-byte header, the channel name and its NUL, the encoded fragment
    EXPECT_LE(8 + channel.size() + 1 + bytes.size(), size_t{t::kFrameDatagramBytes});
  }
  // and the payload is the largest that fits on the longer of the two weights channels
  const std::string eval_channel = t::ChannelName(lan.run.run_id, t::Stream::kEvalWeights);
  EXPECT_EQ(8 + eval_channel.size() + 1 + first.front().size(), size_t{t::kFrameDatagramBytes});
  dut.ResendWeights();
  const auto& all = Received(t::Stream::kWeights, 4 * count);
  ASSERT_EQ(all.size(), 4 * count);

  // the first broadcast and each copy lose every tenth fragment from a different offset
  t::Expectations expect;
  expect.run_id = lan.run.run_id;
  t::WeightsReassembler from_first(t::WeightsReassembler::Options{});
  t::WeightsReassembler from_copies(t::WeightsReassembler::Options{});
  std::optional<WeightsVersion> first_only, together;
  for (size_t i = 0; i < all.size(); ++i) {
    const size_t send = i / count, index = i % count;
    if (index % 10 == send * 3) continue;  // lost on the way
    auto fragment = t::Decode<WeightsFragment>(all[i], expect);
    ASSERT_TRUE(fragment.ok()) << fragment.error().message;
    if (send == 0) {
      if (auto v = from_first.Add(fragment.value())) first_only = std::move(v);
    }
    if (auto v = from_copies.Add(fragment.value())) together = std::move(v);
  }
  EXPECT_FALSE(first_only.has_value());
  ASSERT_TRUE(together.has_value());
  EXPECT_EQ(together->net_params, weights.net_params);
}

TEST_F(BroadcasterTest, ControlCarriesTheCommandAndEachActorsCredit) {
  const int64_t hash = config::ConfigHash(config_);
  ActorTable actors(config_, hash);
  std::string line;
  ASSERT_EQ(actors.OnChunk(testing::ChunkFor(config_, 3, 30, 0, /*actor_steps=*/100), 0, &line),
            ChunkVerdict::kIngest);

  Broadcaster dut(config_, 77, hash, learner_side_.get(), WeightsVersion{});
  dut.PublishControl(ControlCommand::kPause, "final evaluation", 4000, actors);
  const Control control = DecodeOne<Control>(t::Stream::kControl);
  EXPECT_EQ(control.command, ControlCommand::kPause);
  EXPECT_EQ(control.reason, "final evaluation");
  EXPECT_EQ(control.learner_incarnation, 77);
  EXPECT_EQ(control.learner_steps, 4000);
  EXPECT_EQ(control.step_limit, config_.run.steps);
  ASSERT_EQ(control.actor_ids, std::vector<int32_t>{3});
  EXPECT_EQ(control.credit_steps, std::vector<int64_t>{110 + config_.learner.credit_steps});
}

TEST_F(BroadcasterTest, ConfigAndHeartbeatSayWhoTheLearnerIs) {
  const int64_t hash = config::ConfigHash(config_);
  Broadcaster dut(config_, 77, hash, learner_side_.get(), WeightsVersion{});
  int64_t utime = 0;
  const std::vector<uint8_t> journaled = dut.PublishConfig(&utime);
  const ConfigMessage message = DecodeOne<ConfigMessage>(t::Stream::kConfig);
  EXPECT_EQ(Received(t::Stream::kConfig, 1).at(0), journaled);  // the journal gets what was sent
  EXPECT_EQ(message.utime, utime);
  EXPECT_EQ(message.lcm_url, "memq://");
  EXPECT_EQ(message.config_hash, hash);
  EXPECT_EQ(config::ConfigHash(config::ParseRunConfig(message.config_toml, "CONFIG")), hash);

  dut.PublishHeartbeat("running", config::TaskOf(config_).shape, 55);
  const Heartbeat heartbeat = DecodeOne<Heartbeat>(t::Stream::kHeartbeat);
  EXPECT_EQ(heartbeat.role, "learner");
  EXPECT_EQ(heartbeat.state, "running");
  EXPECT_EQ(heartbeat.incarnation, 77);
  EXPECT_EQ(heartbeat.steps, 55);
  EXPECT_EQ(heartbeat.weights_version, 0);
  EXPECT_EQ(heartbeat.env_name, "point-task");
}

}  // namespace
}  // namespace cher::learner
