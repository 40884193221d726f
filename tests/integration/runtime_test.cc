// Integration tests of the runtime (actor/, learner/): real cher-learner and cher-actor processes,
// real LCM (udpm on loopback inside a private network namespace), the real point-maze simulator.
// They check the plumbing — counts, versions, files — not learning.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/util/process.h"
#include "common/util/rng.h"
#include "common/util/thread_pool.h"
#include "tests/integration/eval_log.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

std::string Config(int64_t steps) { return SmallPointMazeConfig(steps); }

// A budget no test reaches: the test ends the run with SIGTERM once it has seen what it needs,
// so how fast this machine trains cannot end the run before the test's event happens.
constexpr int64_t kOpenEndedSteps = 100000000;

int64_t Int(const std::map<std::string, std::string>& row, const std::string& column) {
  return std::stoll(row.at(column));
}

CsvRows ActorRows(const TestRun& run) {
  CsvRows rows;
  for (const auto& row : ReadCsv(run.run_dir() + "/transport.csv")) {
    if (row.at("actor") != "unattributed") rows.push_back(row);
  }
  return rows;
}

void StartAll(TestRun& run) {
  run.Start("learner");
  run.Start("actor0");
  run.Start("actor1");
  run.Start("eval");
}

void ExpectAllExitCleanly(TestRun& run, double timeout_s) {
  EXPECT_EQ(run.Wait("learner", timeout_s), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1", "eval"}) {
    EXPECT_EQ(run.Wait(name, 10), 0) << name << ":\n" << run.Log(name);
  }
}

TEST(RuntimeTest, TwoActorsAndEvalOnPointMaze) {
  TestRun run(Config(3000));
  StartAll(run);
  ExpectAllExitCleanly(run, 120);

  // both actors' chunks arrived with zero loss and no duplicates; their weights advanced
  const CsvRows actors = ActorRows(run);
  ASSERT_EQ(actors.size(), 2u) << run.Log("learner");
  int64_t steps = 0;
  for (const auto& row : actors) {
    // says, when it fails, how the budget was shared and when each process started
    EXPECT_GT(Int(row, "chunks"), 10)
        << "actor " << row.at("actor") << " sent " << Int(row, "steps") << " steps; learner log:\n"
        << run.Log("learner");
    EXPECT_EQ(Int(row, "lost"), 0);
    EXPECT_EQ(Int(row, "duplicates"), 0);
    EXPECT_EQ(Int(row, "late"), 0);
    EXPECT_GT(Int(row, "last_version"), Int(row, "first_version"));
    steps += Int(row, "steps");
  }
  EXPECT_GE(steps, 3000);
  // losses stay finite; updates follow the data
  const CsvRows progress = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(progress.empty());
  for (const auto& row : progress) {
    for (const char* column :
         {"critic_loss_worker", "critic_loss_manager", "actor_loss_worker", "q_worker", "lambda"}) {
      EXPECT_TRUE(std::isfinite(std::stod(row.at(column)))) << column;
    }
  }
  EXPECT_GE(Int(progress.back(), "updates_worker"), 2000);
  // evaluation rows and training episodes appear
  EXPECT_GE(ReadCsv(run.run_dir() + "/eval.csv").size(), 2u);
  EXPECT_GE(ReadCsv(run.run_dir() + "/episodes.csv").size(), 40u);
  std::ifstream journal(run.run_dir() + "/journal.lcm");
  EXPECT_TRUE(journal.good());
  std::ifstream checkpoint(run.run_dir() + "/checkpoints/latest.ckpt");
  EXPECT_TRUE(checkpoint.good());
}

TEST(RuntimeTest, ALearnerOnTwoThreadsSaysWhichScheduleEachLevelKeeps) {
  if (AvailableCpus() < 2) GTEST_SKIP() << "one CPU: learner.threads = 2 is refused here";
  std::string config = Config(1500);
  const std::string one_thread = "threads = 1\n";
  config.replace(config.find(one_thread), one_thread.size(), "threads = 2\n");
  TestRun run(config);
  StartAll(run);
  ExpectAllExitCleanly(run, 120);
  // each level's tuner timed both schedules and the learner logged the one it keeps
  for (const char* level : {"worker", "manager"}) {
    const std::regex line(std::string(level) +
                          " updates: the (split|owned|one-thread) schedule \\(ms an update in "
                          "the best block: split [0-9.]+, owned [0-9.]+, one thread [0-9.]+\\)");
    EXPECT_TRUE(std::regex_search(run.Log("learner"), line)) << run.Log("learner");
  }
}

TEST(RuntimeTest, RestartedActorIsNotStitched) {
  TestRun run(Config(kOpenEndedSteps));
  StartAll(run);
  // kill actor 0 once the learner has taken some of its steps, then start it again
  ASSERT_TRUE(run.WaitFor(
      [&] {
        for (const auto& row : ActorRows(run)) {
          if (row.at("actor") == "0" && Int(row, "steps") > 500) return true;
        }
        return false;
      },
      60))
      << run.Log("learner");
  run.Signal("actor0", SIGKILL);
  EXPECT_EQ(run.Wait("actor0", 5), 128 + SIGKILL);
  run.Start("actor0");
  // training goes on with the new incarnation's chunks
  const auto incarnations_with_chunks = [&] {
    int n = 0;
    for (const auto& row : ActorRows(run)) n += row.at("actor") == "0" && Int(row, "chunks") > 0;
    return n;
  };
  EXPECT_TRUE(run.WaitFor([&] { return incarnations_with_chunks() == 2; }, 60))
      << run.Log("learner");
  run.Signal("learner", SIGTERM);
  ExpectAllExitCleanly(run, 30);
  EXPECT_NE(run.Log("learner").find("actor 0 restarted"), std::string::npos);
  // two incarnations of actor 0, each its own stream
  int incarnations = 0;
  for (const auto& row : ActorRows(run)) {
    if (row.at("actor") == "0") {
      ++incarnations;
      EXPECT_GT(Int(row, "chunks"), 0);
    }
  }
  EXPECT_EQ(incarnations, 2);
}

// The step of the newest "checkpoint at step N" line in a learner log, or -1.
int64_t LastCheckpointStep(const std::string& log) {
  const std::string marker = "checkpoint at step ";
  const size_t at = log.rfind(marker);
  return at == std::string::npos ? -1 : std::stoll(log.substr(at + marker.size()));
}

TEST(RuntimeTest, KilledLearnerResumesFromCheckpoint) {
  TestRun run(Config(kOpenEndedSteps));
  StartAll(run);
  // kill the learner once it has checkpointed past 2000 steps and logged progress
  ASSERT_TRUE(run.WaitFor(
      [&] {
        return LastCheckpointStep(run.Log("learner")) >= 2000 &&
               !ReadCsv(run.run_dir() + "/progress.csv").empty();
      },
      90))
      << run.Log("learner");
  run.Signal("learner", SIGKILL);
  EXPECT_EQ(run.Wait("learner", 5), 128 + SIGKILL);
  const int64_t checkpoint_step = LastCheckpointStep(run.Log("learner"));
  const CsvRows before = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_FALSE(before.empty());
  run.Start("learner", {"--resume"});
  // training continues from the checkpoint, well past it
  EXPECT_TRUE(run.WaitFor(
      [&] {
        const CsvRows rows = ReadCsv(run.run_dir() + "/progress.csv");
        return rows.size() > before.size() && Int(rows.back(), "steps") >= checkpoint_step + 2000;
      },
      90))
      << run.Log("learner");
  run.Signal("learner", SIGTERM);
  ExpectAllExitCleanly(run, 30);
  const std::string log = run.Log("learner");
  EXPECT_NE(log.find("(resumed at step " + std::to_string(checkpoint_step) + ")"),
            std::string::npos)
      << log;
  // counters continued: no progress row after the resume restarts from zero (updates start at
  // learning_starts = 500 steps, one per step)
  const CsvRows after = ReadCsv(run.run_dir() + "/progress.csv");
  ASSERT_GT(after.size(), before.size());
  for (size_t i = before.size(); i < after.size(); ++i) {
    EXPECT_GE(Int(after[i], "steps"), checkpoint_step);
    EXPECT_GE(Int(after[i], "updates_worker"), checkpoint_step - 500);
  }
  // the actors followed the new incarnation's weights (its versions restart at 1): its rows count
  // chunks (the first incarnation's rows are as it last wrote them, at a log interval that may
  // have come before any chunk did, under load)
  const CsvRows actors = ActorRows(run);
  ASSERT_FALSE(actors.empty());
  // a learner's rows follow the earlier segments' rows
  const int64_t last = Int(actors.back(), "learner_incarnation");
  int resumed_rows = 0;
  for (const auto& row : actors) {
    if (Int(row, "learner_incarnation") != last) continue;
    EXPECT_GT(Int(row, "chunks"), 0);
    ++resumed_rows;
  }
  EXPECT_EQ(resumed_rows, 2);
}

TEST(RuntimeTest, ALearnerWhoseActorsFallSilentStopsAfterItsLimitCheckpointedAndSaysWhy) {
  std::string toml = Config(kOpenEndedSteps);
  const std::string section = "[learner]\n";
  toml.replace(toml.find(section), section.size(), section + "silent_actors_stop_s = 3\n");
  TestRun run(toml);
  run.Start("learner");
  run.Start("actor0");
  ASSERT_TRUE(run.WaitFor([&] { return LastCheckpointStep(run.Log("learner")) >= 1000; }, 90))
      << run.Log("learner");
  // the only actor goes (a host cut off, a crash nothing restarts): nothing is heard any more
  run.Signal("actor0", SIGKILL);
  EXPECT_EQ(run.Wait("actor0", 5), 128 + SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  // not before 3 s of silence, and soon after: exit 3, "resume once actors can reach it"
  EXPECT_EQ(run.Wait("learner", 60), kExitWillRecur) << run.Log("learner");
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  EXPECT_GE(waited, 2.0);
  const std::string log = run.Log("learner");
  EXPECT_NE(log.find("cher-learner: no training actor heard for "), std::string::npos) << log;
  EXPECT_NE(log.find("(learner.silent_actors_stop_s = 3)"), std::string::npos) << log;
  // it checkpointed on its way out, past the one the test waited for
  EXPECT_GT(LastCheckpointStep(log), 1000) << log;
}

TEST(RuntimeTest, AFreshEvalActorOfAResumedRunEvaluatesOnTheEpisodesOfItsStep) {
  // the whole run stopped (as at a session's end) and started again with --resume: the new eval
  // actor's evaluation at step S takes block S / every − 1 of the evaluation stream, the block an
  // uninterrupted run uses there, not block 0 again
  TestRun run(Config(kOpenEndedSteps));
  StartAll(run);
  ASSERT_TRUE(run.WaitFor(
      [&] {
        return LastCheckpointStep(run.Log("learner")) >= 3000 &&
               testing::EvaluatedStepsAndFirstDraws(run.Log("eval")).size() >= 2;
      },
      90))
      << run.Log("learner") << run.Log("eval");
  for (const char* name : {"learner", "actor0", "actor1", "eval"}) run.Signal(name, SIGKILL);
  for (const char* name : {"learner", "actor0", "actor1", "eval"}) run.Wait(name, 5);
  const size_t before = testing::EvaluatedStepsAndFirstDraws(run.Log("eval")).size();
  run.Start("learner", {"--resume"});
  run.Start("actor0");
  run.Start("actor1");
  run.Start("eval");
  ASSERT_TRUE(run.WaitFor(
      [&] { return testing::EvaluatedStepsAndFirstDraws(run.Log("eval")).size() >= before + 2; },
      90))
      << run.Log("eval");
  run.Signal("learner", SIGTERM);
  ExpectAllExitCleanly(run, 30);
  const int per_evaluation = 3 * run.config().eval.episodes;  // point-maze's three targets
  const auto evaluated = testing::EvaluatedStepsAndFirstDraws(run.Log("eval"));
  const int64_t every = run.config().eval.every_steps;
  for (size_t i = 0; i < evaluated.size(); ++i) {
    const auto [step, first_draw] = evaluated[i];
    EXPECT_EQ(first_draw, (step / every - 1) * per_evaluation)
        << "evaluation " << i << " at " << step << "\n"
        << run.Log("eval");
  }
}

TEST(RuntimeTest, HostilePublisherIsCountedAndHarmless) {
  TestRun run(Config(kOpenEndedSteps));
  StartAll(run);
  const std::string run_id = run.config().run.run_id;
  transport::LcmTransport hostile(run.config().run.lcm_url);
  // a valid chunk to mutate, as an actor of this run would send it
  TransitionChunk chunk;
  chunk.run_id = run_id;
  chunk.actor_id = 7;
  chunk.actor_incarnation = 99;
  chunk.env_name = "point-maze";
  chunk.obs_dim = 4;
  chunk.context_dim = 2;
  chunk.goal_dim = 2;
  chunk.action_dim = 2;
  chunk.Resize(10, 0);
  const std::vector<uint8_t> valid = transport::Encode(chunk);
  Rng rng(5);
  const std::string transitions = transport::ChannelName(run_id, transport::Stream::kTransitions);
  const std::string weights = transport::ChannelName(run_id, transport::Stream::kWeights);
  const std::string control = transport::ChannelName(run_id, transport::Stream::kControl);
  int sent = 0;
  for (int round = 0; round < 40; ++round) {
    for (const std::string* channel : {&transitions, &weights, &control}) {
      std::vector<uint8_t> bytes = valid;
      switch (rng.Below(4)) {
        case 0:  // flipped bytes
          for (int i = 0; i < 4; ++i) bytes[rng.Below(bytes.size())] ^= 0xff;
          break;
        case 1:  // truncated
          bytes.resize(rng.Below(bytes.size()));
          break;
        case 2:  // a huge count right after the fingerprint area
          for (size_t i = 8; i < 12 && i < bytes.size(); ++i) bytes[i] = 0x7f;
          break;
        default:  // appended junk
          bytes.push_back(0x42);
      }
      hostile.Publish(*channel, bytes);
      ++sent;
    }
    // wrong dimensions, NaN, and a foreign run, well-formed otherwise
    TransitionChunk wrong = chunk;
    wrong.obs_dim = 5;
    wrong.Resize(10, 0);
    hostile.Publish(transitions, transport::Encode(wrong));
    TransitionChunk nan = chunk;
    nan.obs[3] = std::nanf("");
    hostile.Publish(transitions, transport::Encode(nan));
    TransitionChunk foreign = chunk;
    foreign.run_id = "someone-else";
    hostile.Publish(transport::ChannelName("someone-else", transport::Stream::kTransitions),
                    transport::Encode(foreign));
    foreign.run_id = "someone-else-entirely";
    hostile.Publish(transitions, transport::Encode(foreign));
    // the chunk version with frames, to a learner whose task has none (from "actor 8"), and one
    // cut inside its frames
    TransitionChunk framed = chunk;
    framed.actor_id = 8;
    framed.image_bytes = 48;
    framed.Resize(10, 0);
    const std::vector<uint8_t> framed_bytes = transport::Encode(framed);
    hostile.Publish(transitions, framed_bytes);
    hostile.Publish(transitions,
                    std::vector<uint8_t>(framed_bytes.begin(), framed_bytes.end() - 100));
    sent += 6;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(run.Running("learner")) << run.Log("learner");
  EXPECT_EQ(sent, 40 * 9);
  const auto rejected = [&] {
    int64_t total = 0;
    for (const auto& row : ReadCsv(run.run_dir() + "/transport.csv")) {
      for (const auto& [column, value] : row) {
        if (column.rfind("rejected_", 0) == 0) total += std::stoll(value);
      }
    }
    return total;
  };
  // transport.csv is rewritten every log interval; then the run is ended on purpose
  EXPECT_TRUE(run.WaitFor([&] { return rejected() > 40; }, 10));
  run.Signal("learner", SIGTERM);
  ExpectAllExitCleanly(run, 30);
  // counted and dropped; the real actors trained on, losing nothing
  bool framed_counted = false;
  for (const auto& row : ActorRows(run)) {
    if (row.at("actor") == "0" || row.at("actor") == "1") {
      EXPECT_EQ(Int(row, "lost"), 0);
      EXPECT_GT(Int(row, "chunks"), 10);
    }
    // the frame chunks decode, so they are blamed on the actor they name
    if (row.at("actor") == "8") {
      EXPECT_GT(Int(row, "rejected_dimensions"), 20);
      EXPECT_EQ(Int(row, "chunks"), 0);
      framed_counted = true;
    }
  }
  EXPECT_TRUE(framed_counted) << "no transport.csv row for the actor that sent frames";
  EXPECT_GT(rejected(), 40);
}

TEST(RuntimeTest, MismatchedActorIsRejectedByName) {
  TestRun run(Config(2000));
  // a second config for the same run, with a different chunk size: a different config hash
  config::RunConfig other = run.config();
  other.actor.chunk_steps = 25;
  const std::string other_path = run.run_dir() + "/other.toml";
  std::ofstream(other_path) << config::ToToml(other);
  run.Start("learner");
  run.Start("actor0", {}, other_path);
  EXPECT_EQ(run.Wait("actor0", 30), 2) << run.Log("actor0");
  EXPECT_NE(run.Log("actor0").find("rejected this actor"), std::string::npos);
  EXPECT_NE(run.Log("learner").find("config_hash"), std::string::npos) << run.Log("learner");
  run.Signal("learner", SIGTERM);
  EXPECT_EQ(run.Wait("learner", 5), 0);
}

}  // namespace
}  // namespace cher::testing
