// Tests inspect/action_stats.cc on a journal written here: the first and last windows' means,
// spreads and shares at the bounds, against values computed by hand.
#include "inspect/action_stats.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "common/config/run_config.h"
#include "common/util/check.h"
#include "tests/inspect/log_events.h"

namespace cher::inspect {
namespace {

namespace fs = std::filesystem;
namespace t = transport;

constexpr const char* kRun = "point-maze-cher-s1-abc123";

// A journal of a point-task run: its CONFIG, then `chunks` chunks of 5 steps whose actions and
// goals are `value(chunk index)` in every dimension.
std::string WriteJournal(int chunks, double (*value)(int)) {
  const std::string path =
      (fs::temp_directory_path() / ("cher-actions-" + std::to_string(::getpid()) + ".lcm"))
          .string();
  const ConfigMessage config = testing::PointTaskConfig(kRun);
  testing::LogWriter log(path);
  log.Write(t::ChannelName(kRun, t::Stream::kConfig), t::Encode(config), 1);
  for (int k = 0; k < chunks; ++k) {
    TransitionChunk chunk = testing::Chunk(kRun, 0, 1, k);
    for (float& a : chunk.action) a = static_cast<float>(value(k));
    for (float& g : chunk.goal) g = static_cast<float>(4.0 * value(k));  // goals span ±4
    for (float& r : chunk.reward) r = static_cast<float>(k);
    log.Write(t::ChannelName(kRun, t::Stream::kTransitions), t::Encode(chunk), 10 + k);
  }
  return path;
}

TEST(ActionStatsTest, FirstAndLastWindowsAgainstHandComputedFigures) {
  // chunks 0–3 act at alternately −1 and +1 (the bounds); chunks 6–9 at 0.5
  const std::string path =
      WriteJournal(10, [](int k) { return k < 4 ? (k % 2 ? 1.0 : -1.0) : 0.5; });
  const ActionStats dut = SummarizeActions(path, 4);
  fs::remove(path);
  EXPECT_EQ(dut.run_id, kRun);
  EXPECT_EQ(dut.chunks, 10);
  ASSERT_EQ(dut.first.actions.size(), 2u);
  ASSERT_EQ(dut.first.goals.size(), 2u);
  EXPECT_EQ(dut.first.first_chunk, 0);
  EXPECT_EQ(dut.first.steps, 20);
  EXPECT_NEAR(dut.first.actions[0].mean, 0.0, 1e-9);
  EXPECT_NEAR(dut.first.actions[0].sd, 1.0, 1e-9);
  EXPECT_NEAR(dut.first.actions[0].at_low, 0.5, 1e-9);
  EXPECT_NEAR(dut.first.actions[0].at_high, 0.5, 1e-9);
  EXPECT_NEAR(dut.first.goals[1].sd, 4.0, 1e-6);
  EXPECT_NEAR(dut.first.reward_mean, 1.5, 1e-9);  // chunks 0..3
  EXPECT_EQ(dut.last.first_chunk, 6);
  EXPECT_NEAR(dut.last.actions[1].mean, 0.5, 1e-7);
  EXPECT_NEAR(dut.last.actions[1].sd, 0.0, 1e-6);
  EXPECT_EQ(dut.last.actions[1].at_high, 0.0);  // 0.5 is not within 1 % of the bound 1
  EXPECT_NEAR(dut.last.goals[0].mean, 2.0, 1e-6);
  EXPECT_NEAR(dut.last.reward_mean, 7.5, 1e-9);  // chunks 6..9
  const std::string text = FormatActionStats(dut);
  EXPECT_NE(text.find("first 4 chunks"), std::string::npos) << text;
  EXPECT_NE(text.find("action[1]"), std::string::npos) << text;
}

TEST(ActionStatsTest, NotAJournalIsAnErrorNamingTheFile) {
  const std::string path =
      (fs::temp_directory_path() / ("cher-notjournal-" + std::to_string(::getpid()) + ".lcm"))
          .string();
  {
    testing::LogWriter log(path);
    log.Write(t::ChannelName(kRun, t::Stream::kTransitions),
              t::Encode(testing::Chunk(kRun, 0, 1, 0)), 1);
  }
  try {
    SummarizeActions(path, 10);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected CHER/<run>/CONFIG"), std::string::npos)
        << e.what();
  }
  fs::remove(path);
}

}  // namespace
}  // namespace cher::inspect
