// Tests coordinator/report.cc, coordinator/status.cc and coordinator/run_files.cc on what users'
// directories hold: paths with quotes, spaces, `$()` and newlines (the report reaches gnuplot by
// an argument vector and names its files from gnuplot's working directory), a report folder that
// cannot be written, a missing directory, and a run's torn or damaged files. The coordinator's
// own binary is run where its exit code is the point.
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include "common/util/check.h"
#include "common/util/run_program.h"
#include "coordinator/report.h"
#include "coordinator/run_files.h"
#include "coordinator/status.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

bool IsPng(const fs::path& path) {
  const std::string bytes = ReadFile(path);
  return bytes.size() > 1000 && bytes.substr(1, 3) == "PNG";
}

// a run directory as the learner leaves it: config, progress and evaluations; `finished` adds
// the summary.json the coordinator writes from them (final success 0.067, the one before 0.667)
void WriteRun(const fs::path& run, bool finished) {
  fs::create_directories(run);
  WriteFile(run / "config.toml",
            "[run]\nenv = \"point-maze\"\nalgo = \"cher\"\nsteps = 1000\nseed = 0\nrun_id = "
            "\"point-maze-cher-s0-aaaaaa\"\n[eval]\nevery_steps = 250\n");
  WriteFile(run / "progress.csv",
            "steps,return_mean100,lambda,q_worker\n250,-9,0.01,-4\n500,-8,0.02,-3\n"
            "750,-7,0.03,-2\n1000,-6,0.04,-1\n");
  WriteFile(run / "eval.csv",
            "steps,weights_version,episodes,success_rate,average_return\n250,1,5,0.2,-3\n"
            "500,2,5,0.4,-2\n750,3,5,0.66666667,-1\n1000,4,5,0.06666667,-0.5\n");
  if (finished) {
    WriteFile(run / "summary.json",
              "{\"steps\": 1000, \"final_eval\": {\"steps\": 1000, \"weights_version\": 4, "
              "\"episodes\": 5, \"success_rate\": 0.06666667, \"average_return\": -0.5}}");
  }
}

// the coordinator's binary on `args`, run without a shell
ProgramResult Coordinator(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {CHER_COORDINATOR};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProgram({argv, "", ""});
}

std::string ErrorOf(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// a folder name holding everything a shell or gnuplot would act on
fs::path HostileDir(const TempDir& dir) {
  return dir.path() / ("it's a \"run\" $(touch " + (dir.path() / "dollar").string() + ") `touch " +
                       (dir.path() / "backquote").string() + "`; #@x\nsecond line");
}

TEST(ReportPathsTest, ARunWhosePathHoldsQuotesSpacesDollarAndANewlineIsDrawn) {
  TempDir dir;
  const fs::path run = HostileDir(dir) / "run";
  WriteRun(run, true);
  const ProgramResult result = Coordinator({"report", run.string()});
  ASSERT_TRUE(result.ok()) << result.Describe() << "\n" << result.output;
  for (const char* png : {"eval_success", "eval_return", "train_return", "lambda", "q_worker"}) {
    EXPECT_TRUE(IsPng(run / "report" / (std::string(png) + ".png"))) << png;
  }
  EXPECT_NE(result.output.find("report: " + (run / "report" / "README.md").string()),
            std::string::npos)
      << result.output;
  // nothing in the name ran: not in a shell, not in gnuplot's backquotes
  EXPECT_FALSE(fs::exists(dir.path() / "dollar"));
  EXPECT_FALSE(fs::exists(dir.path() / "backquote"));
}

TEST(ReportPathsTest, GnuplotGetsFilesByTheirNameFromItsFolderAndNoLineBreak) {
  EXPECT_EQ(GnuplotFile("/a/it's/report", "/a/it's/report/data/x'y.dat"), "'data/x''y.dat'");
  EXPECT_EQ(GnuplotFile("/a/b\nc/report", "/a/b\nc/trajectories/t.csv"), "'../trajectories/t.csv'");
  const std::string refused = ErrorOf([] { GnuplotFile("/x/report", "/y/a\nb/t.csv"); });
  EXPECT_NE(refused.find("holds a line break, which no gnuplot string can carry"),
            std::string::npos)
      << refused;
  // text: quotes doubled, a line break a space (a single-quoted string ends at its line)
  EXPECT_EQ(GnuplotQuoted("it's\nhere"), "'it''s here'");
}

TEST(ReportPathsTest, AReportThatCannotBeWrittenIsAnErrorNotAnAbort) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run, true);
  WriteFile(run / "report", "a file where the report's folder goes\n");
  const ProgramResult result = Coordinator({"report", run.string()});
  EXPECT_EQ(result.exit_code, 1) << result.Describe() << "\n" << result.output;
  EXPECT_NE(result.output.find("cannot write the report into " + (run / "report").string()),
            std::string::npos)
      << result.output;
}

TEST(ReportPathsTest, AReadOnlyRunDirectoryIsSaidNotAborted) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run, true);
  // a read-only bind mount of the run directory in a mount namespace of a child's own
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (::unshare(CLONE_NEWNS) != 0 ||
        ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) ||
        ::mount(run.c_str(), run.c_str(), nullptr, MS_BIND, nullptr) ||
        ::mount(nullptr, run.c_str(), nullptr, MS_BIND | MS_REMOUNT | MS_RDONLY, nullptr)) {
      ::_exit(77);
    }
    const ProgramResult result = Coordinator({"report", run.string()});
    const bool said =
        result.output.find("cannot write the report into " + (run / "report").string() +
                           ": Read-only file system") != std::string::npos;
    ::_exit(result.exit_code == 1 && said ? 0 : 10 + result.exit_code % 200);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "no mount namespace here (needs root)";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "report exited " << WEXITSTATUS(status) - 10;
}

TEST(StatusPathsTest, AMissingDirectoryIsAnError) {
  TempDir dir;
  const fs::path missing = dir.path() / "no-such-runs";
  const ProgramResult result = Coordinator({"status", missing.string()});
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find(missing.string() + " does not exist"), std::string::npos)
      << result.output;
}

TEST(RunFilesDamageTest, AFinishedRunsTornEvalCsvIsNamedNotReadAsItsPreviousEvaluation) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run, true);
  // the final row cut inside its success rate ("0.06" of "0.06666667"): all five fields
  const std::string eval = ReadFile(run / "eval.csv");
  const size_t cut = eval.rfind("0.06666667") + 4;
  WriteFile(run / "eval.csv", eval.substr(0, cut));
  const std::string why = ErrorOf([&] { ReadRunSnapshot(run.string()); });
  EXPECT_NE(why.find((run / "eval.csv").string() + " is cut at byte " + std::to_string(cut)),
            std::string::npos)
      << why;
  for (const char* command : {"status", "report"}) {
    const ProgramResult result = Coordinator({command, run.string()});
    EXPECT_EQ(result.exit_code, 1) << command << "\n" << result.output;
    EXPECT_NE(result.output.find("eval.csv is cut at byte"), std::string::npos) << result.output;
    EXPECT_EQ(result.output.find("0.67"), std::string::npos) << result.output;
  }
  EXPECT_FALSE(fs::exists(run / "report" / "eval_success.png"));
}

TEST(RunFilesDamageTest, AnUnfinishedRunsLastRowBeingWrittenIsLeftOut) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run, false);
  const std::string eval = ReadFile(run / "eval.csv");
  WriteFile(run / "eval.csv", eval.substr(0, eval.rfind("0.06666667") + 4));
  const RunSnapshot dut = ReadRunSnapshot(run.string());
  ASSERT_TRUE(dut.eval_success.has_value());
  EXPECT_DOUBLE_EQ(*dut.eval_success, 0.66666667);  // the last whole row
  std::ostringstream out;
  EXPECT_EQ(PrintStatus(run.string(), out), 1);
}

TEST(RunFilesDamageTest, AFinishedRunsChangedFigureOrGarbageRowIsNamed) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run, true);
  EXPECT_NO_THROW(ReadRunSnapshot(run.string()));
  // one digit flipped: 0.067 reads 0.667
  std::string eval = ReadFile(run / "eval.csv");
  const std::string good = eval;
  eval.replace(eval.rfind("0.06666667"), 4, "0.66");
  WriteFile(run / "eval.csv", eval);
  std::string why = ErrorOf([&] { ReadRunSnapshot(run.string()); });
  EXPECT_NE(why.find("eval.csv's final evaluation (row 4) has success_rate 0.666667 where "
                     "summary.json records 0.066667"),
            std::string::npos)
      << why;
  // a byte that is no digit, inside the file
  eval = good;
  eval[eval.find("500,2")] = '\x07';
  WriteFile(run / "eval.csv", eval);
  why = ErrorOf([&] { ReadRunSnapshot(run.string()); });
  EXPECT_NE(why.find("eval.csv is damaged at byte"), std::string::npos) << why;
  EXPECT_NE(why.find("steps is '\\x0700', not a number"), std::string::npos) << why;
  // a summary that is not JSON
  WriteFile(run / "eval.csv", good);
  WriteFile(run / "summary.json", "{\"steps\": 10");
  why = ErrorOf([&] { ReadRunSnapshot(run.string()); });
  EXPECT_NE(why.find("summary.json is damaged (not JSON"), std::string::npos) << why;
}

TEST(RunFilesDamageTest, AGarbageConfigFailsTheRunsReportAndStatusAndASweepsListing) {
  TempDir dir;
  const fs::path sweep = dir.path() / "sweep";
  WriteRun(sweep / "good", true);
  WriteRun(sweep / "bad", true);
  WriteFile(sweep / "bad" / "config.toml", "\x8f\x01garbage = [");
  const std::string bad_config = (sweep / "bad" / "config.toml").string();
  for (const char* command : {"status", "report"}) {
    // the run itself: an error naming its config, nothing drawn
    ProgramResult result = Coordinator({command, (sweep / "bad").string()});
    EXPECT_EQ(result.exit_code, 1) << command << "\n" << result.output;
    EXPECT_NE(result.output.find("cannot read the run " + (sweep / "bad").string()),
              std::string::npos)
        << result.output;
    EXPECT_NE(result.output.find(bad_config), std::string::npos) << result.output;
    // the sweep: every other run listed or drawn, the bad one named, and exit 1
    result = Coordinator({command, sweep.string()});
    EXPECT_EQ(result.exit_code, 1) << command << "\n" << result.output;
    EXPECT_NE(result.output.find("1 of 2 runs"), std::string::npos) << result.output;
    EXPECT_NE(result.output.find(bad_config), std::string::npos) << result.output;
  }
  EXPECT_FALSE(fs::exists(sweep / "bad" / "report"));
  const std::string md = ReadFile(sweep / "report" / "README.md");
  EXPECT_NE(md.find("Runs that could not be read"), std::string::npos) << md;
  EXPECT_NE(md.find("| point-maze-cher-s0-aaaaaa |"), std::string::npos) << md;
}

}  // namespace
}  // namespace cher::coordinator
