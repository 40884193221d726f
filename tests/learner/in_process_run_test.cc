// A learner and its actors in one process, over one real LCM on memq:// (support/memq_bus.h):
// the processes' own loops (LearnerProcess::Run, ActorProcess::Run) on threads, real point-maze
// simulations, real messages, and the run directory they write. No process is started.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "actor/actor_process.h"
#include "common/config/run_config.h"
#include "common/envs/registry.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/util/csv.h"
#include "learner/learner_process.h"
#include "support/memq_bus.h"

namespace cher::learner {
namespace {

namespace fs = std::filesystem;

class InProcessRunTest : public ::testing::Test {
 protected:
  InProcessRunTest() {
    config_ = config::ParseRunConfig(R"(
[run]
env = "point-maze"
algo = "cher"
steps = 3000
run_id = "in-process-test"
lcm_url = "memq://"
[exploration]
random_steps = 500
[eval]
enabled = false
[learner]
log_interval_s = 0.2
)",
                                     "in-process test");
    config::Resolve(envs::MakeEnvironment(config_.run.env, config_.env)->spec(), &config_);
    char pattern[] = "/tmp/cher-in-process-test-XXXXXX";
    run_dir_ = ::mkdtemp(pattern);
  }
  ~InProcessRunTest() override {
    std::error_code ignored;
    if (!HasFailure()) fs::remove_all(run_dir_, ignored);
  }

  // transport.csv's rows of one actor id, each as column name → cell
  std::vector<std::map<std::string, std::string>> TransportRows(int actor) const {
    const CsvTable table = CsvTable::Read((run_dir_ / "transport.csv").string());
    std::vector<std::map<std::string, std::string>> rows;
    for (const auto& row : table.rows()) {
      if (row[0] != std::to_string(actor)) continue;
      std::map<std::string, std::string> cells;
      for (size_t i = 0; i < table.header().size(); ++i) cells[table.header()[i]] = row[i];
      rows.push_back(cells);
    }
    return rows;
  }

  config::RunConfig config_;
  fs::path run_dir_;
  support::MemqBus bus_;
};

// an actor on its own thread, its exit code kept
struct ActorThread {
  ActorThread(const config::RunConfig& config, int id, support::MemqBus& bus)
      : transport(bus.NewEndpoint()),
        actor(std::make_unique<actor::ActorProcess>(config, id, false, transport.get())),
        thread([this] { code = actor->Run(); }) {}
  void Join() { thread.join(); }

  std::unique_ptr<transport::Transport> transport;
  std::unique_ptr<actor::ActorProcess> actor;
  int code = -1;
  std::thread thread;
};

TEST_F(InProcessRunTest, TwoActorsFeedTheLearnerAndActOnItsNewerWeightsUntilItStopsThem) {
  // the actors' episode summaries, as any observer hears them
  auto listener = bus_.NewEndpoint();
  std::map<int32_t, std::vector<double>> summary_distance;  // by actor, in order
  listener->Subscribe(transport::ChannelName(config_.run.run_id, transport::Stream::kEpisodes),
                      [&](const std::string&, std::span<const uint8_t> bytes) {
                        auto summary = transport::Decode<EpisodeSummary>(bytes, {});
                        ASSERT_TRUE(summary.ok()) << summary.error().message;
                        const EpisodeSummary& e = summary.value();
                        if (e.is_eval) return;
                        const auto at =
                            std::find(e.info_names.begin(), e.info_names.end(), "distance");
                        ASSERT_NE(at, e.info_names.end());
                        summary_distance[e.actor_id].push_back(e.info[at - e.info_names.begin()]);
                      },
                      {/*queue_capacity=*/0});
  auto transport = bus_.NewEndpoint();
  LearnerProcess learner(config_, run_dir_.string(), /*resume=*/false, transport.get());
  int learner_code = -1;
  std::thread learner_thread([&] { learner_code = learner.Run(); });
  ActorThread a0(config_, 0, bus_), a1(config_, 1, bus_);
  learner_thread.join();  // the step budget: the learner tells the actors to stop
  a0.Join();
  a1.Join();
  EXPECT_EQ(learner_code, 0);
  EXPECT_EQ(a0.code, 0);
  EXPECT_EQ(a1.code, 0);

  int64_t steps = 0;
  for (int actor : {0, 1}) {
    const auto rows = TransportRows(actor);
    ASSERT_EQ(rows.size(), 1u) << "actor " << actor;
    const auto& row = rows[0];
    EXPECT_GT(std::stoll(row.at("chunks")), 0) << actor;
    EXPECT_EQ(row.at("lost"), "0") << actor;
    EXPECT_EQ(row.at("duplicates"), "0") << actor;
    // the actor acted on weights the learner published after its first chunk
    EXPECT_GT(std::stoll(row.at("last_version")), std::stoll(row.at("first_version"))) << actor;
    steps += std::stoll(row.at("steps"));
  }
  EXPECT_GE(steps, config_.run.steps);
  const CsvTable progress = CsvTable::Read((run_dir_ / "progress.csv").string());
  EXPECT_GE(progress.Last("steps").value_or(0), config_.run.steps);
  EXPECT_GT(progress.Last("updates_worker").value_or(0), 0);
  EXPECT_GT(bus_.delivered(), 0);

  // each training episode's summary reports its last step (the learner's episodes.csv row of the
  // same episode, from the chunk), not the next episode's reset
  while (listener->HandleTimeout(0)) {
  }
  const CsvTable episodes = CsvTable::Read((run_dir_ / "episodes.csv").string());
  ASSERT_FALSE(episodes.empty());
  const std::vector<double> actor = episodes.Numbers("actor");
  const std::vector<double> distance = episodes.Numbers("distance");
  std::map<int32_t, size_t> seen;
  for (size_t i = 0; i < episodes.rows().size(); ++i) {
    const auto id = static_cast<int32_t>(actor[i]);
    const std::vector<double>& summaries = summary_distance[id];
    const size_t k = seen[id]++;
    ASSERT_LT(k, summaries.size()) << "actor " << id;
    EXPECT_NEAR(summaries[k], distance[i], 1e-5 * (1 + distance[i])) << "actor " << id << " #" << k;
  }
}

TEST_F(InProcessRunTest, ARestartedActorIsANewIncarnationTheLearnerCreditsAfresh) {
  auto transport = bus_.NewEndpoint();
  LearnerProcess learner(config_, run_dir_.string(), /*resume=*/false, transport.get());
  int learner_code = -1;
  std::thread learner_thread([&] { learner_code = learner.Run(); });
  ActorThread steady(config_, 1, bus_);
  {
    ActorThread first(config_, 0, bus_);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    first.actor->Stop();  // as a killed actor: its steps so far stay with its incarnation
    first.Join();
    EXPECT_EQ(first.code, 0);
  }
  ActorThread restarted(config_, 0, bus_);
  learner_thread.join();
  steady.Join();
  restarted.Join();
  EXPECT_EQ(learner_code, 0);
  EXPECT_EQ(restarted.code, 0);

  const auto rows = TransportRows(0);
  ASSERT_EQ(rows.size(), 2u);  // one row per incarnation
  EXPECT_NE(rows[0].at("incarnation"), rows[1].at("incarnation"));
  for (const auto& row : rows) {
    EXPECT_GT(std::stoll(row.at("chunks")), 0) << row.at("incarnation");
    EXPECT_EQ(row.at("lost"), "0") << row.at("incarnation");
  }
}

}  // namespace
}  // namespace cher::learner
