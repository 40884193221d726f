// Tests coordinator/csv_table.cc.
#include "coordinator/csv_table.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cher::coordinator {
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

}  // namespace
}  // namespace cher::coordinator
