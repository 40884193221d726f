// Tests coordinator/main.cc: the command line of the built cher-coordinator.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include "tests/coordinator/test_support.h"

namespace {

using cher::coordinator::testing::TempDir;
using cher::coordinator::testing::WriteFile;

struct Outcome {
  int code = -1;
  std::string output;
};

Outcome RunCoordinator(const std::string& args) {
  const std::string command = std::string("'") + CHER_COORDINATOR + "' " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  Outcome outcome;
  std::array<char, 512> buffer{};
  while (size_t n = std::fread(buffer.data(), 1, buffer.size(), pipe)) {
    outcome.output.append(buffer.data(), n);
  }
  const int status = ::pclose(pipe);
  outcome.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return outcome;
}

TEST(CliTest, UnknownSubcommandListsTheKnownOnes) {
  const Outcome dut = RunCoordinator("frobnicate");
  EXPECT_EQ(dut.code, 2);
  EXPECT_NE(dut.output.find("unknown subcommand 'frobnicate'"), std::string::npos);
  EXPECT_NE(dut.output.find("train, actors, sweep, report, status, evaluate, ledger, quickstart"),
            std::string::npos);
}

TEST(CliTest, HelpEverywhere) {
  for (const char* sub : {"", "train", "sweep", "report", "status", "quickstart"}) {
    const Outcome dut = RunCoordinator(std::string(sub) + " --help");
    EXPECT_EQ(dut.code, 0) << sub << ": " << dut.output;
    EXPECT_NE(dut.output.find("Usage"), std::string::npos) << sub;
  }
}

TEST(CliTest, BadConfigExitsTwoNamingKeyAndFile) {
  TempDir dir;
  const std::string file = (dir.path() / "bad.toml").string();
  WriteFile(file, "[eval]\nepisodez = 3\n");
  const Outcome dut = RunCoordinator("train --config " + file + " --out " + dir.str());
  EXPECT_EQ(dut.code, 2) << dut.output;
  EXPECT_NE(dut.output.find(file), std::string::npos) << dut.output;
  EXPECT_NE(dut.output.find("eval.episodez"), std::string::npos) << dut.output;
}

TEST(CliTest, LambdaAndDeltaTogetherExitTwo) {
  const Outcome dut = RunCoordinator("train --lambda 0.1 --delta -2");
  EXPECT_EQ(dut.code, 2);
  EXPECT_NE(dut.output.find("--lambda excludes --delta"), std::string::npos) << dut.output;
  const Outcome coop = RunCoordinator("train --coop-ratio 0.5");
  EXPECT_EQ(coop.code, 2);
  EXPECT_NE(coop.output.find("--reference"), std::string::npos) << coop.output;
}

TEST(CliTest, NumbersOutOfRangeAreRefusedNotClampedOrWrapped) {
  // each exits 2 before anything starts, naming the flag and the accepted range
  const struct {
    const char* args;
    const char* says;
  } cases[] = {
      {"train --steps 99999999999999999999", "out of range [1, 1000000000000]"},
      {"train --steps 0", "out of range"},
      {"train --seed 99999999999999999999999", "out of range [0, 18446744073709551615]"},
      {"train --seed -1", "not a whole number"},
      {"train --lambda inf", "not a finite number"},
      {"train --lambda 1e999", "not a finite number"},
      {"train --delta nan", "not a finite number"},
      {"train --delta -inf", "not a finite number"},
      {"train --coop-ratio nan --reference x", "not a finite number"},
      {"train --actors 1000", "out of range [1, 64]"},
  };
  for (const auto& c : cases) {
    const Outcome dut = RunCoordinator(c.args);
    EXPECT_EQ(dut.code, 2) << c.args << ": " << dut.output;
    EXPECT_NE(dut.output.find(c.says), std::string::npos) << c.args << ": " << dut.output;
  }
}

TEST(CliTest, ResumeTakesNoConfigFlags) {
  TempDir dir;
  const Outcome dut = RunCoordinator("train --resume " + dir.str() + " --steps 5");
  EXPECT_EQ(dut.code, 2);
  EXPECT_NE(dut.output.find("takes no config flags"), std::string::npos) << dut.output;
}

TEST(CliTest, StatusOfAnEmptyDirectory) {
  TempDir dir;
  const Outcome dut = RunCoordinator("status " + dir.str());
  EXPECT_EQ(dut.code, 0);
  EXPECT_NE(dut.output.find("no runs in"), std::string::npos) << dut.output;
}

}  // namespace
