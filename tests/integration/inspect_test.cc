// Integration test of inspect/ and learner/journal_replay.cc against a real run: learner, two
// actors and an eval actor in a private network namespace, lcm-logger and `cher-inspect live`
// beside them. The run's journal must be summarised exactly as the learner counted it
// (transport.csv), the bus log as heard, the live view must show every process soon after it
// starts, and replaying the journal must rebuild the learner's final parameters bit for bit.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/nn/precision.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/util/thread_pool.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

// The small run at the TD3 width with its learner's products split across 2 threads (at most
// the CPUs there are), so that its replay at 1 thread shows the split changes no weight.
std::string Config(int64_t steps) {
  std::string text = SmallPointMazeConfig(steps, /*seed=*/3);
  for (const char* net :
       {"[algo.worker]\nhidden = [64, 64]", "[algo.manager]\nhidden = [64, 64]"}) {
    std::string wide = net;
    wide.replace(wide.find("[64, 64]"), 8, "[256, 256]");
    text.replace(text.find(net), std::string(net).size(), wide);
  }
  const int threads = std::min(2, AvailableCpus());
  const std::string one_thread = "[learner]\nthreads = 1\n";
  text.replace(text.find(one_thread), one_thread.size(),
               "[learner]\nthreads = " + std::to_string(threads) + "\n");
  return text;
}

// A budget the test never reaches: it ends the run with SIGTERM once the live view has shown
// what it checks, so a fast machine cannot finish the run before the view sees it.
constexpr int64_t kOpenEndedSteps = 100000000;

// Whether the live view has printed a learner line holding every one of `parts`.
bool LiveShowsLearner(const std::string& path, const std::vector<std::string>& parts) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.find(" learner ") == std::string::npos) continue;
    bool all = true;
    for (const std::string& part : parts) all = all && line.find(part) != std::string::npos;
    if (all) return true;
  }
  return false;
}

std::string Bin(const std::string& name) { return std::string(CHER_BIN_DIR) + "/" + name; }

// `cher-inspect log --json`: its exit status says whether the log was read to its end
nlohmann::json InspectLog(const std::string& path) {
  int code = 0;
  const std::string out = RunCommand(Bin("cher-inspect") + " log " + path + " --json", &code);
  const nlohmann::json summary = nlohmann::json::parse(out);
  EXPECT_EQ(code, summary["complete"].get<bool>() ? 0 : 1) << out;
  return summary;
}

std::string ParamsLine(const std::string& text) {
  std::smatch match;
  EXPECT_TRUE(std::regex_search(text, match, std::regex("params [0-9a-f]{16}"))) << text;
  return match.empty() ? "" : match.str(0);
}

// forged chunks of a third actor, as a real one of this run would send them, with sequence
// gaps and a restart, so the counts compared below are not all zero
void PublishGappedActor(const TestRun& run) {
  transport::LcmTransport lcm(run.config().run.lcm_url);
  const std::string channel =
      transport::ChannelName(run.config().run.run_id, transport::Stream::kTransitions);
  TransitionChunk c;
  c.run_id = run.config().run.run_id;
  c.actor_id = 7;
  c.env_name = run.config().run.env;
  c.config_hash = config::ConfigHash(run.config());
  const rl::TaskShape shape = config::TaskOf(run.config()).shape;
  c.obs_dim = shape.obs_dim;
  c.context_dim = shape.context_dim;
  c.goal_dim = shape.goal_dim;
  c.action_dim = shape.action_dim;
  c.Resize(10, 0);
  const std::vector<std::pair<int64_t, int64_t>> sends = {
      {1001, 0}, {1001, 1}, {1001, 4}, {1002, 0}, {1002, 2}};  // (incarnation, seq)
  for (const auto& [incarnation, seq] : sends) {
    c.actor_incarnation = incarnation;
    c.seq = seq;
    c.actor_steps = seq * 10;
    lcm.Publish(channel, transport::Encode(c));
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  // an episode summary of another version of the types: same body, another fingerprint
  EpisodeSummary episode;
  episode.run_id = run.config().run.run_id;
  std::vector<uint8_t> other = transport::Encode(episode);
  other[7] ^= 0x5a;
  lcm.Publish(transport::ChannelName(run.config().run.run_id, transport::Stream::kEpisodes), other);
}

TEST(InspectTest, LoggedRunIsSummarisedWatchedAndReplayed) {
  TestRun run(Config(kOpenEndedSteps));
  const std::string dir = run.run_dir();
  run.StartProgram("logger", {"/usr/bin/lcm-logger", "--lcm-url=" + run.config().run.lcm_url,
                              "--flush-interval=100", "--quiet", dir + "/log.lcm"});
  run.StartProgram("live", {Bin("cher-inspect"), "live", "--run", dir, "--seconds", "200"},
                   dir + "/live.txt");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (const char* name : {"learner", "actor0", "actor1", "eval"}) run.Start(name);
  ASSERT_TRUE(run.WaitFor(
      [&] {
        for (const auto& row : ReadCsv(dir + "/transport.csv")) {
          if (row.at("actor") == "0" && std::stoll(row.at("chunks")) > 0) return true;
        }
        return false;
      },
      60))
      << run.Log("learner");
  PublishGappedActor(run);
  // the run goes on until the view has shown the learner's rates and the counted rejection, and
  // the journal holds more than the half replayed below
  EXPECT_TRUE(run.WaitFor(
      [&] {
        const CsvRows progress = ReadCsv(dir + "/progress.csv");
        return !progress.empty() && std::stoll(progress.back().at("steps")) >= 3000 &&
               LiveShowsLearner(dir + "/live.txt", {"updates_per_s=", "rejected=1"});
      },
      60))
      << run.Log("live");
  run.Signal("learner", SIGTERM);
  EXPECT_EQ(run.Wait("learner", 30), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1", "eval"}) {
    EXPECT_EQ(run.Wait(name, 10), 0) << name << ":\n" << run.Log(name);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the logger's last flush
  run.Signal("logger", SIGINT);
  run.Signal("live", SIGTERM);
  EXPECT_EQ(run.Wait("live", 5), 0) << run.Log("live");
  run.Wait("logger", 5);

  // the journal, summarised, holds exactly what the learner counted per (actor, incarnation)
  const nlohmann::json journal = InspectLog(dir + "/journal.lcm");
  EXPECT_TRUE(journal["complete"].get<bool>()) << journal.dump(2);
  // every journal event carries its seal, verified by the read
  EXPECT_EQ(journal["sealed_events"].get<int64_t>(), journal["events"].get<int64_t>());
  EXPECT_EQ(journal["unsealed_events"].get<int64_t>(), 0);
  std::map<std::pair<std::string, std::string>, nlohmann::json> streams;
  for (const auto& s : journal["actor_streams"]) {
    streams[{std::to_string(s["actor"].get<int>()),
             std::to_string(s["incarnation"].get<int64_t>())}] = s;
  }
  int checked = 0;
  int64_t gaps = 0;
  for (const auto& row : ReadCsv(dir + "/transport.csv")) {
    if (row.at("actor") == "unattributed") continue;
    // a late chunk that fills a gap would be a gap in the journal but not lost in transport.csv
    ASSERT_EQ(row.at("late"), "0");
    const auto found = streams.find({row.at("actor"), row.at("incarnation")});
    ASSERT_NE(found, streams.end()) << row.at("actor") << "/" << row.at("incarnation");
    EXPECT_EQ(found->second["chunks"].get<int64_t>(), std::stoll(row.at("chunks")));
    EXPECT_EQ(found->second["steps"].get<int64_t>(), std::stoll(row.at("steps")));
    EXPECT_EQ(found->second["gaps"].get<int64_t>(), std::stoll(row.at("lost")));
    gaps += found->second["gaps"].get<int64_t>();
    ++checked;
  }
  EXPECT_EQ(checked, 4);  // actors 0 and 1, and the forged actor's two incarnations
  EXPECT_EQ(static_cast<size_t>(checked), streams.size());
  EXPECT_EQ(gaps, 3);  // seqs 2 and 3 of incarnation 1001, seq 1 of 1002
  EXPECT_EQ(journal["restarts"]["7"], 1);
  const std::string run_id = run.config().run.run_id;
  const std::string ingest = transport::ChannelName(run_id, transport::Stream::kIngest);
  const std::string transitions = transport::ChannelName(run_id, transport::Stream::kTransitions);
  const int64_t journal_chunks = journal["channels"][transitions]["messages"].get<int64_t>();
  // a record per chunk, and the learner's start record (of no chunks) after its CONFIG
  EXPECT_EQ(journal["channels"][ingest]["messages"].get<int64_t>(), journal_chunks + 1);

  // the ingest records, exported: one CSV row each, in journal order
  int export_code = 0;
  const std::string csv =
      RunCommand(Bin("cher-inspect") + " log " + dir + "/journal.lcm --export " + ingest + " --csv",
                 &export_code);
  ASSERT_EQ(export_code, 0) << csv;
  std::stringstream csv_lines(csv);
  std::string header;
  std::getline(csv_lines, header);
  EXPECT_EQ(header.rfind("log_utime,utime,run_id,learner_incarnation,record_index,", 0), 0u)
      << header;
  int64_t rows = 0;
  for (std::string line; std::getline(csv_lines, line);) {
    std::string index = ",";  // appended, not `"," + to_string(…)`: GCC 12's false -Wrestrict
    index += std::to_string(rows);
    index += ",";
    EXPECT_NE(line.find(index), std::string::npos) << line;
    ++rows;
  }
  EXPECT_EQ(rows, journal_chunks + 1);

  // the bus log holds every stream of the run, as heard: every chunk the learner took, and more
  const nlohmann::json bus = InspectLog(dir + "/log.lcm");
  for (const transport::Stream stream :
       {transport::Stream::kTransitions, transport::Stream::kWeights, transport::Stream::kEpisodes,
        transport::Stream::kMetrics, transport::Stream::kHeartbeat, transport::Stream::kControl,
        transport::Stream::kIngest, transport::Stream::kConfig}) {
    const std::string channel = transport::ChannelName(run_id, stream);
    ASSERT_TRUE(bus["channels"].contains(channel)) << channel << "\n" << bus.dump(2);
    EXPECT_GT(bus["channels"][channel]["messages"].get<int64_t>(), 0) << channel;
    EXPECT_EQ(bus["channels"][channel]["fingerprint_mismatch"].get<int64_t>(),
              stream == transport::Stream::kEpisodes ? 1 : 0)
        << channel;
  }
  // the start record is the journal's alone
  EXPECT_EQ(bus["channels"][ingest]["messages"].get<int64_t>(), journal_chunks);
  EXPECT_GE(bus["channels"][transitions]["messages"].get<int64_t>(), journal_chunks);
  EXPECT_EQ(bus["restarts"]["7"], 1);

  // replaying the journal rebuilds the final parameters bit for bit
  int code = 0;
  const std::string replay = RunCommand(
      Bin("cher-learner") + " --replay " + dir + "/journal.lcm --out " + dir + "/replay", &code);
  ASSERT_EQ(code, 0) << replay;
  const std::string live_params =
      RunCommand(Bin("cher-inspect") + " params " + dir + "/checkpoints/latest.ckpt", &code);
  ASSERT_EQ(code, 0) << live_params;
  const std::string replayed_params =
      RunCommand(Bin("cher-inspect") + " params " + dir + "/replay/checkpoints/latest.ckpt", &code);
  ASSERT_EQ(code, 0) << replayed_params;
  EXPECT_EQ(ParamsLine(replay), ParamsLine(live_params)) << replay << live_params;
  EXPECT_EQ(replayed_params, live_params);  // every network's hash
  // ... whatever the threads: the run's learner split its products across 2, this replay none
  EXPECT_NE(replay.find("at " + std::to_string(std::min(2, AvailableCpus())) + " thread"),
            std::string::npos)
      << replay;
  const std::string one_thread =
      RunCommand(Bin("cher-learner") + " --replay " + dir + "/journal.lcm --out " + dir +
                     "/replay-1thread --threads 1",
                 &code);
  ASSERT_EQ(code, 0) << one_thread;
  EXPECT_NE(one_thread.find("at 1 thread, fp32 products\n"), std::string::npos) << one_thread;
  EXPECT_EQ(ParamsLine(one_thread), ParamsLine(live_params)) << one_thread << live_params;
  // ... and the hash sees a difference: half the journal gives other parameters
  const std::string half =
      RunCommand(Bin("cher-learner") + " --replay " + dir + "/journal.lcm --out " + dir +
                     "/replay-half --until-step 1500",
                 &code);
  ASSERT_EQ(code, 0) << half;
  EXPECT_NE(ParamsLine(half), ParamsLine(live_params));

  // a damaged journal is refused, saying where, rather than replayed to a wrong end
  std::filesystem::copy_file(dir + "/journal.lcm", dir + "/torn.lcm");
  std::filesystem::resize_file(dir + "/torn.lcm",
                               std::filesystem::file_size(dir + "/torn.lcm") - 7);
  const std::string torn = RunCommand(
      Bin("cher-learner") + " --replay " + dir + "/torn.lcm --out " + dir + "/replay-torn 2>&1",
      &code);
  EXPECT_EQ(code, 1) << torn;
  EXPECT_NE(torn.find("is damaged at byte"), std::string::npos) << torn;

  // the live view showed every process within 2 s of its first heartbeat on the bus (the bus
  // log's receive time): the view's own lag, not how long a loaded machine takes to start one
  const std::string heartbeats_csv = dir + "/heartbeats.csv";
  RunCommand(Bin("cher-inspect") + " log " + dir + "/log.lcm --export " +
                 transport::ChannelName(run_id, transport::Stream::kHeartbeat) + " --csv > " +
                 heartbeats_csv,
             &code);
  ASSERT_EQ(code, 0);
  std::map<std::string, double> first_heartbeat_s;
  for (const auto& row : ReadCsv(heartbeats_csv)) {
    const std::string who =
        row.at("role") == "actor" ? "actor" + row.at("actor_id") : row.at("role");
    first_heartbeat_s.try_emplace(who, std::stod(row.at("log_utime")) * 1e-6);
  }
  std::ifstream live_file(dir + "/live.txt");
  std::map<std::string, double> first_seen_s;
  bool learner_metrics = false, counted_rejection = false;
  const std::regex line_pattern(R"(^live t=([0-9.]+) (actor=[0-9]+|eval|learner) (.*)$)");
  for (std::string line; std::getline(live_file, line);) {
    std::smatch match;
    if (!std::regex_match(line, match, line_pattern)) continue;
    const std::string who = match.str(2) == "actor=0"   ? "actor0"
                            : match.str(2) == "actor=1" ? "actor1"
                                                        : match.str(2);
    first_seen_s.try_emplace(who, std::stod(match.str(1)));
    if (who == "learner" && match.str(3).find("updates_per_s=") != std::string::npos) {
      learner_metrics = true;
    }
    if (who == "learner" && match.str(3).find("rejected=1") != std::string::npos) {
      counted_rejection = true;  // the other version's episode summary
    }
  }
  for (const char* name : {"actor0", "actor1", "eval"}) {
    ASSERT_TRUE(first_seen_s.count(name)) << name << " never shown:\n" << run.Log("live");
    ASSERT_TRUE(first_heartbeat_s.count(name)) << name << " sent no heartbeat";
    EXPECT_LE(first_seen_s[name] - first_heartbeat_s[name], 2.0) << name;
  }
  EXPECT_TRUE(learner_metrics);
  EXPECT_TRUE(counted_rejection);
}

// A run whose networks multiply at bf16 (nn.precision), its learner on 2 threads: its journal
// replays at bf16 to the live learner's final parameters bit for bit, at 1 thread and at 2.
TEST(InspectTest, ABf16RunsJournalReplaysToItsWeightsAtOneAndTwoThreads) {
  if (!nn::Bf16Available()) GTEST_SKIP() << "this CPU has no avx512_bf16";
  if (AvailableCpus() < 2) GTEST_SKIP() << "one CPU: no 2-thread learner to compare";
  // the small networks: the bf16 products run in every layer but the output one at any width
  std::string toml = SmallPointMazeConfig(2000, /*seed=*/4, "[nn]\nprecision = \"bf16\"\n");
  const std::string one_thread = "[learner]\nthreads = 1\n";
  ASSERT_NE(toml.find(one_thread), std::string::npos);
  toml.replace(toml.find(one_thread), one_thread.size(), "[learner]\nthreads = 2\n");
  TestRun run(toml);
  for (const char* name : {"learner", "actor0", "actor1", "eval"}) run.Start(name);
  ASSERT_EQ(run.Wait("learner", 150), 0) << run.Log("learner");
  EXPECT_NE(run.Log("learner").find(", bf16 products"), std::string::npos) << run.Log("learner");
  const std::string dir = run.run_dir();
  int code = 0;
  const std::string live =
      RunCommand(Bin("cher-inspect") + " params " + dir + "/checkpoints/latest.ckpt", &code);
  ASSERT_EQ(code, 0) << live;
  for (const int threads : {1, 2}) {
    const std::string out = dir + "/replay-" + std::to_string(threads);
    const std::string replay =
        RunCommand(Bin("cher-learner") + " --replay " + dir + "/journal.lcm --out " + out +
                       " --threads " + std::to_string(threads),
                   &code);
    ASSERT_EQ(code, 0) << replay;
    EXPECT_NE(replay.find(", bf16 products"), std::string::npos) << replay;
    EXPECT_EQ(ParamsLine(replay), ParamsLine(live)) << threads << " threads\n" << replay << live;
  }
  // the run's config.toml says how it was computed
  std::ifstream config_file(dir + "/config.toml");
  const std::string config_text((std::istreambuf_iterator<char>(config_file)),
                                std::istreambuf_iterator<char>());
  EXPECT_NE(config_text.find("[nn]\nprecision = \"bf16\"\n"), std::string::npos) << config_text;
}

}  // namespace
}  // namespace cher::testing
