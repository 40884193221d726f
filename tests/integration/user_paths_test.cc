// Tests actor/video.cc and inspect/main.cc through the real binaries, run as argument vectors
// (run_program.h): an --out path holding quotes, spaces, `$()`, backquotes and a newline gets the
// file and runs nothing else, an --out ffmpeg cannot write is ffmpeg's error and exit 1 (not a
// SIGPIPE), and `cher-inspect actions` and `log --export` on a bit-flipped or cut journal say
// where it stopped, exiting 1 for damage and 0 for a torn tail.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/config/run_config.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/event_log.h"
#include "common/util/run_program.h"
#include "tests/inspect/log_events.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {
namespace fs = std::filesystem;
namespace t = transport;

const std::string kBin = CHER_BIN_DIR;

// a checkpoint of a freshly initialised learner, as `--video` finds it in a run
void WriteFreshCheckpoint(const TestRun& run) {
  rl::LearnerCore core(run.config().algo, config::TaskOf(run.config()));
  std::ostringstream bytes;
  core.Save(bytes, /*with_replay=*/false);
  const std::string path = rl::CheckpointPaths(run.run_dir()).latest;
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << rl::EncodeCheckpoint(bytes.str(), "");
}

// cher-inspect run in `cwd` (where a shell that ran a name's commands would leave its files)
ProgramResult Inspect(const std::vector<std::string>& args, const std::string& cwd = "") {
  std::vector<std::string> argv = {kBin + "/cher-inspect"};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProgram({argv, cwd, ""});
}

TEST(UserPathsTest, AVideoOutPathWithEveryShellCharacterGetsTheFileAndRunsNothingElse) {
  TestRun run(SmallPointMazeConfig(1000));
  WriteFreshCheckpoint(run);
  const fs::path witness = fs::path(run.run_dir()) / "witness";
  fs::create_directories(witness);
  const fs::path dir =
      fs::path(run.run_dir()) /
      "it's a \"video\" $(touch dollar) `touch backquote`; touch semicolon #\nline";
  fs::create_directories(dir);
  // a colon would make ffmpeg look for a protocol: the name reaches it as the file's
  for (const std::string& name :
       {std::string("a'b $(touch x) | touch y.mp4"), std::string("c:d.png")}) {
    const ProgramResult result = Inspect({"video", run.run_dir(), "--out", (dir / name).string(),
                                          "--max-steps", "4", "--width", "32", "--height", "24"},
                                         witness.string());
    ASSERT_TRUE(result.ok()) << name << ": " << result.Describe() << "\n" << result.output;
    EXPECT_GT(fs::file_size(dir / name), 100u) << name;
    EXPECT_NE(result.output.find("4 frames"), std::string::npos) << result.output;
  }
  EXPECT_TRUE(fs::is_empty(witness)) << "something in the name ran";
}

TEST(UserPathsTest, AVideoFfmpegCannotWriteIsItsErrorAndExitOne) {
  TestRun run(SmallPointMazeConfig(1000));
  WriteFreshCheckpoint(run);
  const std::string out = run.run_dir() + "/no-such-folder/a.mp4";
  // full-size frames: more than a pipe holds, so the old popen died of SIGPIPE (exit 141)
  const ProgramResult result = Inspect({"video", run.run_dir(), "--out", out, "--max-steps", "6"});
  EXPECT_EQ(result.exit_code, 1) << result.Describe() << "\n" << result.output;
  EXPECT_NE(result.output.find("ffmpeg could not write " + out), std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("No such file or directory"), std::string::npos) << result.output;
}

// A sealed journal (every event followed by its seal, as the learner writes it) of `run`'s task:
// CONFIG, then 8 chunks. @returns the chunks' byte offsets.
std::vector<int64_t> WriteSealedJournal(const TestRun& run, const std::string& path) {
  const config::RunConfig& c = run.config();
  const rl::TaskShape shape = config::TaskOf(c).shape;
  ConfigMessage config;
  config.run_id = c.run.run_id;
  config.config_toml = config::ToToml(c);
  config.config_hash = config::ConfigHash(c);
  inspect::testing::LogWriter log(path);
  int64_t eventnum = 0;
  auto sealed = [&](const std::string& channel, const std::vector<uint8_t>& bytes, int64_t utime) {
    log.Write(channel, bytes, utime);
    log.Write(t::kSealChannel, t::SealFor(eventnum, channel, utime, bytes), utime);
    eventnum += 2;
  };
  sealed(t::ChannelName(c.run.run_id, t::Stream::kConfig), t::Encode(config), 1);
  std::vector<int64_t> offsets;
  for (int k = 0; k < 8; ++k) {
    TransitionChunk chunk;
    chunk.run_id = c.run.run_id;
    chunk.actor_incarnation = 1;
    chunk.seq = k;
    chunk.env_name = c.run.env;
    chunk.obs_dim = shape.obs_dim;
    chunk.context_dim = shape.context_dim;
    chunk.goal_dim = shape.goal_dim;
    chunk.action_dim = shape.action_dim;
    chunk.Resize(5, 0);
    offsets.push_back(0);
    sealed(t::ChannelName(c.run.run_id, t::Stream::kTransitions), t::Encode(chunk), 10 + k);
    offsets.back() = log.offsets[log.offsets.size() - 2];
  }
  return offsets;
}

TEST(UserPathsTest, ADamagedJournalIsExitOneAndATornOneSaysWhereItStops) {
  TestRun run(SmallPointMazeConfig(1000));
  const std::string journal = run.run_dir() + "/journal.lcm";
  const std::string channel = t::ChannelName(run.config().run.run_id, t::Stream::kTransitions);
  std::vector<int64_t> offsets = WriteSealedJournal(run, journal);
  // a bit flipped inside chunk 5
  {
    std::fstream file(journal, std::ios::in | std::ios::out | std::ios::binary);
    file.seekg(offsets[5] + 60);
    const char c = static_cast<char>(file.get());
    file.seekp(offsets[5] + 60);
    file.put(static_cast<char>(c ^ 0x01));
  }
  const std::string at = "damaged at byte " + std::to_string(offsets[5]);
  ProgramResult result = Inspect({"actions", journal, "--chunks", "3"});
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find(at), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("5 chunks before byte"), std::string::npos) << result.output;
  result = Inspect({"log", journal, "--export", channel, "--csv"});
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find(at), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("the export covers only the events before it"), std::string::npos)
      << result.output;
  // a journal cut inside its last seal, as a killed learner leaves it
  offsets = WriteSealedJournal(run, journal);
  fs::resize_file(journal, fs::file_size(journal) - 7);
  const std::string cut = "cut at byte " + std::to_string(offsets[7]);
  result = Inspect({"actions", journal, "--chunks", "3"});
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find(cut), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("the summary stops there"), std::string::npos) << result.output;
  result = Inspect({"log", journal, "--export", channel, "--csv"});
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find(cut), std::string::npos) << result.output;
}

}  // namespace
}  // namespace cher::testing
