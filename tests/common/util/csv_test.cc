// Tests common/util/csv.cc: reading run files while they grow, appending, superseding.
#include "common/util/csv.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher {
namespace {

TEST(CsvTableTest, ReadsColumnsByName) {
  const CsvTable dut = CsvTable::Parse("steps,q_worker,name\n10,-1.5,a\n20,,\"b,c\"\n");
  ASSERT_EQ(dut.rows().size(), 2u);
  EXPECT_EQ(dut.Numbers("steps"), (std::vector<double>{10, 20}));
  const std::vector<double> q = dut.Numbers("q_worker");
  EXPECT_EQ(q[0], -1.5);
  EXPECT_TRUE(std::isnan(q[1]));
  EXPECT_EQ(dut.rows()[1][2], "b,c");
  EXPECT_EQ(*dut.Last("steps"), 20);
  EXPECT_FALSE(dut.Last("q_worker").has_value());
  EXPECT_TRUE(std::isnan(dut.Numbers("absent")[0]));
}

TEST(CsvTableTest, DropsALineBeingWritten) {
  // a learner appending while we read: the last line has no newline yet, or too few fields
  const CsvTable torn = CsvTable::Parse("steps,eval\n10,0.5\n20,0.7\n30,0.");
  EXPECT_EQ(torn.rows().size(), 2u);
  EXPECT_EQ(*torn.Last("eval"), 0.7);
  const CsvTable short_row = CsvTable::Parse("steps,eval\n10,0.5\n20\n");
  EXPECT_EQ(short_row.rows().size(), 1u);
}

TEST(CsvTableTest, AbsentFileIsEmpty) {
  const CsvTable dut = CsvTable::Read("/nonexistent/progress.csv");
  EXPECT_TRUE(dut.empty());
  EXPECT_FALSE(dut.Last("steps").has_value());
}

std::string Text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CsvAppenderTest, AFileOfAnEarlierBuildGetsTheNewLastColumnsAndAnotherTableIsRefused) {
  const std::string path = ::testing::TempDir() + "/extend-" + std::to_string(::getpid()) + ".csv";
  // two whole rows and a torn third of a table that had two columns less
  std::ofstream(path) << "steps,q\n100,1\n200,2\n30";
  {
    CsvAppender dut(path, {"steps", "q", "a", "b"});
    dut.Row({"300", "3", "4", "5"});
  }
  const CsvTable table = CsvTable::Read(path);
  EXPECT_EQ(table.header(), (std::vector<std::string>{"steps", "q", "a", "b"}));
  ASSERT_EQ(table.rows().size(), 3u);
  EXPECT_EQ(table.rows()[1], (std::vector<std::string>{"200", "2", "", ""}));
  EXPECT_EQ(table.rows()[2], (std::vector<std::string>{"300", "3", "4", "5"}));
  // a header that is not the start of this table's is another table's
  EXPECT_THROW(CsvAppender(path, {"steps", "r"}), Error);
  EXPECT_THROW(CsvAppender(path, {"q", "steps", "a", "b", "c"}), Error);
  std::filesystem::remove(path);
}

TEST(CsvTest, CsvLineQuotesWhatSplitCsvLineGivesBack) {
  const std::vector<std::string> cells = {"plain", "a,b", "say \"hi\"", "two\nlines", ""};
  EXPECT_EQ(CsvLine(cells), "plain,\"a,b\",\"say \"\"hi\"\"\",\"two\nlines\",");
  EXPECT_EQ(SplitCsvLine(CsvLine({"plain", "a,b", "say \"hi\""})),
            (std::vector<std::string>{"plain", "a,b", "say \"hi\""}));
}

TEST(CsvAppenderTest, SupersededRowsAreKeptOnceEvenWhenAKillRepeatsTheMove) {
  const std::string dir = ::testing::TempDir() + "/supersede-" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/progress.csv", side = dir + "/progress.superseded.csv";
  std::string before;
  {
    CsvAppender table(path, {"steps", "value"});
    for (int s = 1000; s <= 5000; s += 1000) table.Row({std::to_string(s), "1.5"});
    table.Flush();
    before = Text(path);
    EXPECT_EQ(table.Supersede("steps", 3000, side), 2);
  }
  EXPECT_EQ(Text(path), "steps,value\n1000,1.5\n2000,1.5\n3000,1.5\n");
  EXPECT_EQ(Text(side), "steps,value\n4000,1.5\n5000,1.5\n");
  // a kill after the side file's append and before the rewrite: the main file still holds the
  // rows, and the next incarnation moves the same block again
  std::ofstream(path, std::ios::trunc) << before;
  {
    CsvAppender table(path, {"steps", "value"});
    EXPECT_EQ(table.Supersede("steps", 3000, side), 2);
  }
  EXPECT_EQ(Text(side), "steps,value\n4000,1.5\n5000,1.5\n") << "no row twice";
  // a later resume that supersedes other rows appends them
  {
    CsvAppender table(path, {"steps", "value"});
    table.Row({"4000", "2.5"});
    table.Flush();
    EXPECT_EQ(table.Supersede("steps", 3000, side), 1);
  }
  EXPECT_EQ(Text(side), "steps,value\n4000,1.5\n5000,1.5\n4000,2.5\n");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cher
