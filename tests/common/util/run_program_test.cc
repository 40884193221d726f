// Tests common/util/run_program.cc: arguments reach the program as they are (no shell), output to
// a file or captured, the exit status, a pipe to the program's input, and a child that dies with
// its parent.
#include "common/util/run_program.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/util/check.h"
#include "tests/common/util/temp_dir.h"

namespace cher {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// a name a shell would act on at every character class it knows
std::string HostileName(const fs::path& dir) {
  return "it's a \"name\" $(touch " + (dir / "dollar").string() + ") `touch " +
         (dir / "backquote").string() + "`; touch " + (dir / "semicolon").string() +
         " | x & \\ *\nsecond line";
}

TEST(RunProgramTest, EveryArgumentReachesTheProgramAsItIsAndNothingElseRuns) {
  TempDir dir;
  const std::string name = HostileName(dir.path());
  const ProgramResult dut = RunProgram({{"printf", "[%s]", name, "", "two words"}, "", ""});
  EXPECT_TRUE(dut.ok()) << dut.Describe() << dut.output;
  EXPECT_EQ(dut.output, "[" + name + "][][two words]");
  for (const char* file : {"dollar", "backquote", "semicolon"}) {
    EXPECT_FALSE(fs::exists(dir.path() / file)) << file;
  }
}

TEST(RunProgramTest, OutputGoesToAFileOrIsCapturedAndTheExitCodeComesBack) {
  TempDir dir;
  const fs::path log = dir.path() / ("a log's\nname.log");
  ProgramSpec spec{{"/bin/sh", "-c", "echo out; echo err >&2; exit 3"}, "", log.string()};
  ProgramResult dut = RunProgram(spec);
  EXPECT_EQ(dut.exit_code, 3);
  EXPECT_FALSE(dut.ok());
  EXPECT_EQ(dut.Describe(), "exit 3");
  EXPECT_EQ(dut.output, "");
  dut = RunProgram(spec);  // appended
  EXPECT_EQ(ReadFile(log), "out\nerr\nout\nerr\n");
  spec.output_path.clear();
  dut = RunProgram(spec);
  EXPECT_EQ(dut.output, "out\nerr\n");
  // a signal is 128 + its number, as a shell says
  dut = RunProgram({{"/bin/sh", "-c", "kill -9 $$"}, "", ""});
  EXPECT_EQ(dut.exit_code, 128 + SIGKILL);
  EXPECT_EQ(dut.Describe().rfind("signal 9", 0), 0u) << dut.Describe();
}

TEST(RunProgramTest, TheWorkingDirectoryIsSetWithoutAShell) {
  TempDir dir;
  const fs::path work = dir.path() / "a dir's $(x)\nname";
  fs::create_directories(work);
  const ProgramResult dut = RunProgram({{"pwd"}, work.string(), ""});
  EXPECT_EQ(dut.output, work.string() + "\n");
}

TEST(RunProgramTest, AProgramThatCannotStartIsAnErrorThatSaysWhy) {
  TempDir dir;
  try {
    RunProgram({{"cher-no-such-program"}, "", ""});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot run cher-no-such-program: it is not on PATH"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(RunProgram({{"/no/such/program"}, "", ""}), Error);
  try {
    RunProgram({{"pwd"}, (dir.path() / "missing").string(), ""});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("in " + (dir.path() / "missing").string() +
                                         ": No such file or directory"),
              std::string::npos)
        << e.what();
  }
  try {
    RunProgram({{"true"}, "", (dir.path() / "missing" / "log").string()});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("cannot open " + (dir.path() / "missing" / "log").string()),
        std::string::npos)
        << e.what();
  }
}

TEST(RunProgramTest, APipeFeedsTheProgramsInput) {
  ProgramPipe dut({{"cat"}, "", ""});
  const std::string text = "frame one\nframe two\n";
  ASSERT_TRUE(dut.Write({reinterpret_cast<const uint8_t*>(text.data()), text.size()}));
  const ProgramResult result = dut.Finish();
  EXPECT_TRUE(result.ok()) << result.Describe();
  EXPECT_EQ(result.output, text);
}

TEST(RunProgramTest, AReaderThatIsGoneMakesWriteFalseNotASigpipe) {
  // a program that refuses its output file and exits, as ffmpeg does
  ProgramPipe dut({{"/bin/sh", "-c", "echo cannot open the output >&2; exit 1"}, "", ""});
  const std::vector<uint8_t> frame(1 << 20, 7);
  bool written = true;
  for (int i = 0; i < 64 && written; ++i) written = dut.Write(frame);
  EXPECT_FALSE(written) << "a megabyte 64 times into a program that reads nothing";
  const ProgramResult result = dut.Finish();
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_EQ(result.output, "cannot open the output\n");
  // this process is still here, and SIGPIPE is not left pending
  sigset_t pending;
  sigpending(&pending);
  EXPECT_FALSE(sigismember(&pending, SIGPIPE));
}

TEST(RunProgramTest, AProgramDiesWithItsParent) {
  int pids[2];
  ASSERT_EQ(::pipe(pids), 0);
  const pid_t middle = ::fork();
  ASSERT_GE(middle, 0);
  if (middle == 0) {
    // a parent that starts a long program and ends without stopping it
    ProgramPipe sleeper({{"sleep", "30"}, "", ""});
    const pid_t pid = sleeper.pid();
    [[maybe_unused]] ssize_t n = ::write(pids[1], &pid, sizeof pid);
    ::_exit(0);
  }
  ::close(pids[1]);
  pid_t sleeper = 0;
  ASSERT_EQ(::read(pids[0], &sleeper, sizeof sleeper), static_cast<ssize_t>(sizeof sleeper));
  ::close(pids[0]);
  ::waitpid(middle, nullptr, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  auto gone = [sleeper] {
    std::ifstream stat("/proc/" + std::to_string(sleeper) + "/stat");
    if (!stat.good()) return true;
    std::string text((std::istreambuf_iterator<char>(stat)), {});
    const size_t paren = text.rfind(')');
    return paren != std::string::npos && paren + 2 < text.size() && text[paren + 2] == 'Z';
  };
  while (!gone() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(gone()) << "sleep " << sleeper << " outlived its parent";
}

TEST(RunProgramTest, FindProgramLooksOnPathAndTakesAPathAsItIs) {
  const std::optional<std::string> sh = FindProgram("sh");
  ASSERT_TRUE(sh.has_value());
  EXPECT_EQ(fs::path(*sh).filename(), "sh");
  EXPECT_EQ(FindProgram("/bin/sh"), std::optional<std::string>("/bin/sh"));
  EXPECT_FALSE(FindProgram("cher-no-such-program").has_value());
  EXPECT_FALSE(FindProgram("/tmp").has_value()) << "a directory is no program";
}

}  // namespace
}  // namespace cher
