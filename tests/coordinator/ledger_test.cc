// Tests coordinator/ledger.cc: docs/RESULTS.md's claim ledger is what the committed results give,
// its verdicts follow their rules, and a ledger naming what is not there is an error.
#include "coordinator/ledger.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/util/check.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;
using testing::WriteFinalEval;
using testing::WriteRun;

TEST(LedgerTest, TheLedgerBelowIsTheCommittedResults) {
  // the table in docs/RESULTS.md, redrawn from results/: a figure that drifts from the runs
  // fails here (redraw it with `cher-coordinator ledger results/ledger.toml`)
  const std::string doc = ReadFile(CHER_SOURCE_DIR "/docs/RESULTS.md");
  const std::string begin = "<!-- ledger begin -->\n", end = "<!-- ledger end -->";
  const size_t from = doc.find(begin), to = doc.find(end);
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  const std::string committed = doc.substr(from + begin.size(), to - from - begin.size());
  EXPECT_EQ(LedgerTable(CHER_SOURCE_DIR "/results/ledger.toml", CHER_SOURCE_DIR "/results"),
            committed);
}

TEST(LedgerTest, VerdictsFollowTheDirectionAndThePermutationP) {
  EXPECT_EQ(Verdict("greater", 0.2, 0.04), "supported");
  EXPECT_EQ(Verdict("greater", 0.2, 0.10), "seen, not separated");
  EXPECT_EQ(Verdict("greater", -0.2, 0.10), "not seen");
  EXPECT_EQ(Verdict("greater", -0.2, 0.05), "contradicted");
  EXPECT_EQ(Verdict("greater", 0.0, 1.0), "not seen");
  EXPECT_EQ(Verdict("at least", -0.2, 0.10), "not contradicted");
  EXPECT_EQ(Verdict("at least", 0.2, 0.01), "not contradicted");
  EXPECT_EQ(Verdict("at least", -0.2, 0.01), "contradicted");
}

TEST(LedgerTest, TwoSweepsAreComparedOnTheEpisodesBothPlayed) {
  // the new sweep's runs were evaluated on the common episodes too, the old one's only on their
  // own: the claim is tested on their own, never the common episodes against the others
  TempDir dir;
  for (int seed : {0, 1}) {
    const std::string name = "point-maze-hrl-s" + std::to_string(seed);
    WriteRun(dir.path() / "old" / (name + "-aaaaaa"), "hrl", seed, 0);
    const fs::path run = dir.path() / "new" / (name + "-bbbbbb");
    WriteRun(run, "hrl", seed, 0, "[nn]\nprecision = \"bf16\"\n");
    WriteFinalEval(run, 0.1, -2.0);
  }
  WriteFile(dir.path() / "ledger.toml",
            "[[claim]]\nquote = \"q\"\nwhere = \"§1\"\ntask = \"t\"\nsection = \"s\"\n"
            "measure = \"success\"\ndirection = \"at least\"\na_sweep = \"new\"\n"
            "a = \"point-maze hrl bf16\"\nb_sweep = \"old\"\nb = \"point-maze hrl\"\n");
  const std::string table = LedgerTable((dir.path() / "ledger.toml").string(), dir.str());
  EXPECT_NE(table.find("| eval success (each run's own, at its final step (eval.csv)) | "
                       "point-maze hrl bf16 2 / point-maze hrl 2 | 0.000 |"),
            std::string::npos)
      << table;
}

TEST(LedgerTest, AClaimOnWhatIsNotThereIsAnErrorNamingIt) {
  TempDir dir;
  fs::create_directories(dir.path() / "empty-sweep");
  const std::string claim =
      "[[claim]]\nquote = \"q\"\nwhere = \"§1\"\ntask = \"t\"\nsection = \"s\"\n"
      "measure = \"success\"\ndirection = \"greater\"\na = \"x\"\nb = \"y\"\na_sweep = ";
  for (const auto& [sweep, why] : {std::pair{"\"missing\"", "no sweep"},
                                   std::pair{"\"empty-sweep\"", "holds no run of 'x'"}}) {
    WriteFile(dir.path() / "ledger.toml", claim + sweep + "\n");
    try {
      LedgerTable((dir.path() / "ledger.toml").string(), dir.str());
      FAIL() << sweep;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("ledger claim 'q'"), std::string::npos) << e.what();
    }
  }
  WriteFile(dir.path() / "ledger.toml", "[[claim]]\nquote = \"q\"\n");
  EXPECT_THROW(LedgerTable((dir.path() / "ledger.toml").string(), dir.str()), Error);
}

}  // namespace
}  // namespace cher::coordinator
