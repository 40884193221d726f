// Tests inspect/live_view.cc: the view built from encoded messages, as LCM would deliver them.
#include "inspect/live_view.h"

#include <gtest/gtest.h>

#include "tests/inspect/log_events.h"

namespace cher::inspect {
namespace {

constexpr const char* kRun = "point-maze-cher-s1-abc123";

std::string Channel(transport::Stream stream) { return transport::ChannelName(kRun, stream); }

TEST(LiveViewTest, RatesStatesReturnsAndRejections) {
  LiveView dut(kRun);
  Heartbeat hb;
  hb.run_id = kRun;
  hb.role = "actor";
  hb.actor_id = 0;
  hb.incarnation = 11;
  hb.state = "running";
  hb.weights_version = 3;
  dut.Handle(Channel(transport::Stream::kHeartbeat), transport::Encode(hb));
  Heartbeat learner = hb;
  learner.role = "learner";
  learner.actor_id = -1;
  learner.incarnation = 5;
  learner.weights_version = 4;
  dut.Handle(Channel(transport::Stream::kHeartbeat), transport::Encode(learner));
  dut.Render(1'000'000, false);
  // two chunks of 5 steps in 0.5 s, acted by version 3 while the learner is at 4
  for (int64_t seq : {0, 1}) {
    TransitionChunk c = testing::Chunk(kRun, 0, 11, seq);
    c.weights_version = 3;
    dut.Handle(Channel(transport::Stream::kTransitions), transport::Encode(c));
  }
  EpisodeSummary episode;
  episode.run_id = kRun;
  episode.actor_id = 0;
  episode.actor_incarnation = 11;
  episode.episode_return = -12.5;
  dut.Handle(Channel(transport::Stream::kEpisodes), transport::Encode(episode));
  EpisodeSummary eval = episode;
  eval.is_eval = true;
  eval.actor_id = -1;
  eval.success = true;
  eval.weights_version = 4;
  dut.Handle(Channel(transport::Stream::kEpisodes), transport::Encode(eval));
  dut.Handle(Channel(transport::Stream::kMetrics),
             transport::Encode(testing::SomeMetrics(kRun, 10)));
  // another run's chunk on this run's channel, and damaged bytes: counted, not shown
  dut.Handle(Channel(transport::Stream::kTransitions),
             transport::Encode(testing::Chunk("someone-else", 3, 1, 0)));
  std::vector<uint8_t> damaged = transport::Encode(testing::Chunk(kRun, 4, 1, 0));
  damaged.resize(damaged.size() / 2);
  dut.Handle(Channel(transport::Stream::kTransitions), damaged);

  const std::string text = dut.Render(1'500'000, false);
  EXPECT_NE(text.find("actor=0 incarnation=11 state=running chunks_per_s=4.0 steps_per_s=20.0 "
                      "staleness=1 last_return=-12.5"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("actor=3"), std::string::npos) << text;
  EXPECT_EQ(text.find("actor=4"), std::string::npos) << text;
  EXPECT_EQ(dut.rejected(), 2);
  EXPECT_NE(text.find("learner state=running steps=10 updates=5"), std::string::npos) << text;
  EXPECT_NE(text.find("critic_loss_worker=0.25"), std::string::npos) << text;
  EXPECT_NE(text.find("evaluation last episode success, version 4: 1/1"), std::string::npos)
      << text;
  // the terminal form redraws from the top-left corner and names the same figures
  const std::string screen = dut.Render(2'500'000, true);
  EXPECT_EQ(screen.rfind("\x1b[H\x1b[2J", 0), 0u);
  EXPECT_NE(screen.find("actor 0  running"), std::string::npos) << screen;
}

}  // namespace
}  // namespace cher::inspect
