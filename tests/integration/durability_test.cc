// Fault injection on real processes (docs/RELIABILITY.md): a learner SIGKILLed at random points
// of one run and resumed each time, a second writer on a held run directory, and bit flips in the
// journal and the checkpoints. Each case asserts what is kept. CHER_DURABILITY_KILLS (default 3)
// and CHER_DURABILITY_SEED (default 1) make the long variant, run by hand (docs/RELIABILITY.md).
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <regex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kOpenEndedSteps = 100000000;

std::string Bin(const std::string& name) { return std::string(CHER_BIN_DIR) + "/" + name; }

int EnvInt(const char* name, int fallback) {
  const char* value = std::getenv(name);
  return value ? std::atoi(value) : fallback;
}

int64_t LastSteps(const TestRun& run) {
  const CsvRows rows = ReadCsv(run.run_dir() + "/progress.csv");
  return rows.empty() ? 0 : std::stoll(rows.back().at("steps"));
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// the step the newest "(resumed at step N)" line names, or -1 for a fresh start after it
int64_t LastResumeStep(const std::string& log) {
  const size_t incarnation = log.rfind("] incarnation ");
  const size_t at = log.rfind("(resumed at step ");
  if (at == std::string::npos || at < incarnation) return -1;
  return std::stoll(log.substr(at + std::string("(resumed at step ").size()));
}

// the steps column of a run file, in file order
std::vector<int64_t> Steps(const std::string& path) {
  std::vector<int64_t> steps;
  for (const auto& row : ReadCsv(path)) steps.push_back(std::stoll(row.at("steps")));
  return steps;
}

void FlipByte(const std::string& path, int64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(offset);
  char c = 0;
  f.get(c);
  f.seekp(offset);
  f.put(static_cast<char>(c ^ 0x5A));
}

std::string ParamsLine(const std::string& text) {
  std::smatch match;
  EXPECT_TRUE(std::regex_search(text, match, std::regex("params [0-9a-f]{16}"))) << text;
  return match.empty() ? "" : match.str(0);
}

// `cher-learner --replay` of the run's journal goes through its `resumes` resumes and ends at the
// live learner's final weights, bit for bit (the params hash of its checkpoint and of latest.ckpt)
void ExpectReplayReachesTheLiveWeights(TestRun& run, int resumes) {
  int code = 0;
  const std::string replay = RunCommand(Bin("cher-learner") + " --replay " + run.run_dir() +
                                            "/journal.lcm --out " + run.run_dir() + "/replay",
                                        &code);
  ASSERT_EQ(code, 0) << replay;
  EXPECT_NE(replay.find(std::to_string(resumes) + " resumes"), std::string::npos) << replay;
  const std::string live = RunCommand(
      Bin("cher-inspect") + " params " + run.run_dir() + "/checkpoints/latest.ckpt", &code);
  ASSERT_EQ(code, 0) << live;
  EXPECT_EQ(ParamsLine(replay), ParamsLine(live));
}

// checkpoints every 1000 steps (and the replay buffer in them, the default), so kills fall
// between them
std::string Config() { return SmallPointMazeConfig(kOpenEndedSteps, 3); }

TEST(DurabilityTest, ALearnerKilledAtRandomPointsLosesNothingItCheckpointed) {
  const int kills = EnvInt("CHER_DURABILITY_KILLS", 3);
  const int seed = EnvInt("CHER_DURABILITY_SEED", 1);
  std::mt19937 random(static_cast<unsigned>(seed));
  TestRun run(Config());
  run.Start("learner");
  run.Start("actor0");
  run.Start("actor1");
  int resumed_starts = 0;  // a kill before the first checkpoint restarts the learner afresh
  int64_t started_at = 0;  // the step the current incarnation started from
  for (int kill = 0; kill < kills; ++kill) {
    // a random number of steps past where this incarnation started (so it ingests some), then
    // a random moment within a log interval
    const int64_t target = started_at + std::uniform_int_distribution<int64_t>(400, 1600)(random);
    ASSERT_TRUE(run.WaitFor([&] { return LastSteps(run) >= target; }, 120))
        << "kill " << kill << ": the run did not reach step " << target << "\n"
        << run.Log("learner");
    std::this_thread::sleep_for(
        std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 500)(random)));
    run.Signal("learner", SIGKILL);
    ASSERT_EQ(run.Wait("learner", 10), 128 + SIGKILL);
    const bool has_checkpoint = fs::exists(run.run_dir() + "/checkpoints/latest.ckpt") ||
                                fs::exists(run.run_dir() + "/checkpoints/previous.ckpt");
    resumed_starts += has_checkpoint;
    const int incarnations = Count(run.Log("learner"), "] incarnation ");
    run.Start("learner",
              has_checkpoint ? std::vector<std::string>{"--resume"} : std::vector<std::string>{});
    ASSERT_TRUE(
        run.WaitFor([&] { return Count(run.Log("learner"), "] incarnation ") > incarnations; }, 30))
        << run.Log("learner");
    started_at = std::max<int64_t>(0, LastResumeStep(run.Log("learner")));
  }
  const int64_t last_target = started_at + 1000;
  ASSERT_TRUE(run.WaitFor([&] { return LastSteps(run) >= last_target; }, 120))
      << run.Log("learner");
  run.Signal("learner", SIGTERM);
  ASSERT_EQ(run.Wait("learner", 30), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1"}) EXPECT_EQ(run.Wait(name, 30), 0) << run.Log(name);
  const std::string log = run.Log("learner");
  EXPECT_EQ(Count(log, "(resumed at step "), resumed_starts) << log;

  // the journal reads whole, every event verified by its seal
  const std::string journal = run.run_dir() + "/journal.lcm";
  int code = 0;
  const std::string text = RunCommand(Bin("cher-inspect") + " log " + journal + " --json", &code);
  ASSERT_EQ(code, 0) << text;
  const nlohmann::json summary = nlohmann::json::parse(text);
  EXPECT_TRUE(summary["complete"].get<bool>()) << summary.dump(2);
  const int64_t events = summary["events"].get<int64_t>();
  EXPECT_EQ(summary["sealed_events"].get<int64_t>(), events);
  EXPECT_EQ(summary["learner_incarnations"].size(), static_cast<size_t>(kills + 1));

  // and replays, across every resume, to the live learner's final weights bit for bit
  ASSERT_NO_FATAL_FAILURE(ExpectReplayReachesTheLiveWeights(run, kills));

  // the run's files never count a step twice nor go back
  for (const char* file : {"progress.csv", "episodes.csv"}) {
    const std::vector<int64_t> steps = Steps(run.run_dir() + "/" + file);
    ASSERT_FALSE(steps.empty()) << file;
    for (size_t i = 1; i < steps.size(); ++i) {
      ASSERT_GE(steps[i], steps[i - 1]) << file << " row " << i;
    }
  }
  // the chunks the actors sent to a dead learner are not the next one's losses
  int64_t lost = 0, chunks = 0;
  for (const auto& row : ReadCsv(run.run_dir() + "/transport.csv")) {
    if (row.at("actor") == "unattributed") continue;
    lost += std::stoll(row.at("lost"));
    chunks += std::stoll(row.at("chunks"));
  }
  EXPECT_GT(chunks, 0);
  EXPECT_LE(lost, 2) << "of " << chunks << " chunks";
  const int cuts = Count(log, "journal: cut a torn tail");
  std::cout << "durability: seed " << seed << ", " << kills << " kills survived, " << cuts
            << " torn journal tails cut, " << events << " journal events verified, "
            << Count(log, "moved to the *.superseded.csv files") << " resumes superseded rows\n";

  // a byte changed inside the journal: detected and named by inspect, replay and a resume
  const auto size = static_cast<int64_t>(fs::file_size(journal));
  FlipByte(journal, size / 2);
  const std::string damaged = RunCommand(Bin("cher-inspect") + " log " + journal + " 2>&1", &code);
  EXPECT_EQ(code, 1) << damaged;
  EXPECT_NE(damaged.find("is damaged at byte"), std::string::npos) << damaged;
  const std::string refused = RunCommand(
      Bin("cher-learner") + " --replay " + journal + " --out " + run.run_dir() + "/replay2 2>&1",
      &code);
  EXPECT_EQ(code, 1) << refused;
  EXPECT_NE(refused.find("damaged at byte"), std::string::npos) << refused;
  run.Start("learner", {"--resume"});
  EXPECT_EQ(run.Wait("learner", 30), 3) << run.Log("learner");
  EXPECT_NE(run.Log("learner").find("not at its tail"), std::string::npos);
  EXPECT_EQ(static_cast<int64_t>(fs::file_size(journal)), size);  // nothing cut, nothing added
}

TEST(DurabilityTest, KillsJustAfterCheckpointsLeaveAJournalThatReachesThem) {
  // small chunks, so the journal's stdio buffer holds several of them and their ingest records:
  // a learner killed the moment it logs a checkpoint must already have synced the journal up
  // to it, or the resumed run's journal names a resume point no replay reaches
  constexpr int kKills = 3;
  TestRun run(SmallPointMazeConfig(kOpenEndedSteps, 5, "chunk_steps = 10\n"));
  run.Start("learner");
  run.Start("actor0");
  run.Start("actor1");
  for (int kill = 0; kill < kKills; ++kill) {
    // watched every millisecond, so the kill lands before the learner has handled many more
    // chunks (each a chance for the buffer to fill and go out)
    const int checkpoints = Count(run.Log("learner"), "checkpoint at step ");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (Count(run.Log("learner"), "checkpoint at step ") <= checkpoints) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << run.Log("learner");
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    run.Signal("learner", SIGKILL);
    ASSERT_EQ(run.Wait("learner", 10), 128 + SIGKILL);
    const int incarnations = Count(run.Log("learner"), "] incarnation ");
    run.Start("learner", {"--resume"});
    ASSERT_TRUE(
        run.WaitFor([&] { return Count(run.Log("learner"), "] incarnation ") > incarnations; }, 30))
        << run.Log("learner");
  }
  const int64_t resumed_at = LastResumeStep(run.Log("learner"));
  ASSERT_TRUE(run.WaitFor([&] { return LastSteps(run) >= resumed_at + 300; }, 120))
      << run.Log("learner");
  run.Signal("learner", SIGTERM);
  ASSERT_EQ(run.Wait("learner", 30), 0) << run.Log("learner");
  for (const char* name : {"actor0", "actor1"}) EXPECT_EQ(run.Wait(name, 30), 0) << run.Log(name);
  ASSERT_NO_FATAL_FAILURE(ExpectReplayReachesTheLiveWeights(run, kKills));
}

TEST(DurabilityTest, ASecondLearnerOnAHeldRunDirectoryIsRefusedAndTheFirstGoesOn) {
  TestRun run(Config());
  run.Start("learner");
  run.Start("actor0");
  ASSERT_TRUE(run.WaitFor([&] { return LastSteps(run) >= 500; }, 60)) << run.Log("learner");
  run.StartProgram("second", {Bin("cher-learner"), "--config", run.config_path(), "--run-dir",
                              run.run_dir(), "--resume"});
  EXPECT_EQ(run.Wait("second", 20), 3) << run.Log("second");
  const std::string second = run.Log("second");
  EXPECT_NE(second.find("run.lock is held by pid"), std::string::npos) << second;
  EXPECT_NE(second.find("cher-learner"), std::string::npos) << second;
  // the first is unharmed: it trains on and finishes cleanly
  const int64_t at = LastSteps(run);
  EXPECT_TRUE(run.WaitFor([&] { return LastSteps(run) >= at + 1000; }, 60)) << run.Log("learner");
  run.Signal("learner", SIGTERM);
  EXPECT_EQ(run.Wait("learner", 30), 0) << run.Log("learner");
  EXPECT_EQ(run.Wait("actor0", 30), 0) << run.Log("actor0");
}

TEST(DurabilityTest, ADamagedCheckpointFallsBackToThePreviousOneOrIsRefused) {
  TestRun run(Config());
  run.Start("learner");
  run.Start("actor0");
  // two checkpoints at least (one every 1000 steps)
  ASSERT_TRUE(run.WaitFor([&] { return LastSteps(run) >= 2600; }, 90)) << run.Log("learner");
  run.Signal("learner", SIGKILL);
  ASSERT_EQ(run.Wait("learner", 10), 128 + SIGKILL);
  const std::string dir = run.run_dir() + "/checkpoints/";
  ASSERT_TRUE(fs::exists(dir + "previous.ckpt"));
  FlipByte(dir + "latest.ckpt", static_cast<int64_t>(fs::file_size(dir + "latest.ckpt")) / 3);
  run.Start("learner", {"--resume"});
  ASSERT_TRUE(run.WaitFor(
      [&] { return run.Log("learner").find("(resumed at step ") != std::string::npos; }, 30))
      << run.Log("learner");
  std::string log = run.Log("learner");
  EXPECT_NE(log.find("fails its checksum in section 'learner-core'"), std::string::npos) << log;
  EXPECT_NE(log.find("resuming from the previous checkpoint"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(dir + "latest.ckpt.damaged"));
  run.Signal("learner", SIGKILL);
  ASSERT_EQ(run.Wait("learner", 10), 128 + SIGKILL);

  // both damaged: refused, with a code a supervisor does not retry
  for (const char* name : {"latest.ckpt", "previous.ckpt"}) {
    if (fs::exists(dir + name)) FlipByte(dir + name, 100);
  }
  run.Start("learner", {"--resume"});
  EXPECT_EQ(run.Wait("learner", 30), 3) << run.Log("learner");
  log = run.Log("learner");
  EXPECT_NE(log.find("no usable checkpoint"), std::string::npos) << log;
  run.Signal("actor0", SIGTERM);
  EXPECT_EQ(run.Wait("actor0", 30), 0) << run.Log("actor0");
}

TEST(DurabilityTest, AFullDiskStopsTheRunCleanlyAndItResumesOnceThereIsSpace) {
  if (::geteuid() != 0) GTEST_SKIP() << "a private mount namespace for the small disk needs root";
  // this test process's own mounts from here on; its children inherit them
  if (::unshare(CLONE_NEWNS) != 0) {
    GTEST_SKIP() << "no private mount namespace here: " << std::strerror(errno);
  }
  // the small disk must not propagate to the host's mounts: this namespace's mounts made private.
  // Where "/" is no mount point (a chroot), that cannot be done without reaching the host's own
  // mount, so the test says so and steps aside
  if (::mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    GTEST_SKIP() << "cannot make this mount namespace private (" << std::strerror(errno)
                 << (errno == EINVAL ? ": / is no mount point here, as in a chroot" : "")
                 << "); the small disk would reach the host's mounts";
  }
  const fs::path root =
      fs::temp_directory_path() / ("cher-full-disk-" + std::to_string(::getpid()));
  const fs::path disk = root / "disk";
  fs::create_directories(disk);
  // room for the journal and two small checkpoints, not for a third beside them
  if (::mount("tmpfs", disk.c_str(), "tmpfs", 0, "size=6m") != 0) {
    const int error = errno;
    fs::remove_all(root);
    GTEST_SKIP() << "cannot mount a small tmpfs here: " << std::strerror(error);
  }
  const std::string config = (root / "small.toml").string();
  std::ofstream(config) << SmallPointMazeConfig(8000, 4);
  const std::string train = "CHER_CONFIGS_DIR=" CHER_SOURCE_DIR "/configs " +
                            Bin("cher-coordinator") +
                            " train --env point-maze --algo cher --config " + config;
  int code = 0;
  const std::string full = RunCommand(train + " --out " + disk.string() + " 2>&1", &code);
  EXPECT_EQ(code, 1) << full;
  EXPECT_NE(full.find("No space left on device"), std::string::npos) << full;
  EXPECT_NE(full.find("exit 3 (not restarted"), std::string::npos) << full;  // one try, no storm
  // the resume command comes with the condition that it needs
  EXPECT_NE(full.find("once the learner's reason above is mended, continue it with"),
            std::string::npos)
      << full;
  const size_t resume_at = full.find("train --resume ");
  ASSERT_NE(resume_at, std::string::npos) << full;
  const std::string run = full.substr(resume_at + 15, full.find('\n', resume_at) - resume_at - 15);
  // pids.json says why the run stopped
  {
    std::ifstream in(run + "/pids.json");
    const nlohmann::json pids = nlohmann::json::parse(in);
    EXPECT_NE(pids.value("stop_reason", std::string()).find("No space left on device"),
              std::string::npos)
        << pids.dump(2);
  }
  // nothing half-written is left, and a good checkpoint is
  for (const auto& entry : fs::recursive_directory_iterator(run)) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << entry.path();
    EXPECT_EQ(name.find(".new"), std::string::npos) << entry.path();
  }
  const std::string params =
      RunCommand(Bin("cher-inspect") + " params " + run + "/checkpoints/latest.ckpt --config " +
                     run + "/config.toml 2>&1",
                 &code);
  EXPECT_EQ(code, 0) << params;

  // space again: the run resumes from that checkpoint and finishes
  ASSERT_EQ(::mount("tmpfs", disk.c_str(), "tmpfs", MS_REMOUNT, "size=256m"), 0)
      << std::strerror(errno);
  const std::string resumed =
      RunCommand("CHER_CONFIGS_DIR=" CHER_SOURCE_DIR "/configs " + Bin("cher-coordinator") +
                     " train --resume " + run + " 2>&1",
                 &code);
  EXPECT_EQ(code, 0) << resumed;
  EXPECT_TRUE(fs::exists(run + "/summary.json")) << resumed;
  const std::string journal =
      RunCommand(Bin("cher-inspect") + " log " + run + "/journal.lcm", &code);
  EXPECT_EQ(code, 0) << journal;
  ::umount2(disk.c_str(), MNT_DETACH);
  fs::remove_all(root);
}

}  // namespace
}  // namespace cher::testing
