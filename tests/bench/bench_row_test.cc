// Tests bench/bench_row.cc: the ratio's direction by unit, and --learner-threads' list.
#include "bench/bench_row.h"

#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace cher::bench {
namespace {

std::string ErrorOf(const std::string& text, int cpus) {
  try {
    ParseThreadCounts(text, cpus);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(BenchRowTest, RatesAreBetterHigherAndCostsLower) {
  EXPECT_DOUBLE_EQ(*Ratio({"r", 300.0, 100.0, Unit::kPerS}), 3.0);
  EXPECT_DOUBLE_EQ(*Ratio({"t", 25.0, 100.0, Unit::kUs}), 4.0);
  EXPECT_FALSE(Ratio({"n", 1.0, std::nullopt, Unit::kPerS}).has_value());
}

TEST(BenchRowTest, ThreadCountsAreReadSortedUpToTheCpus) {
  EXPECT_EQ(ParseThreadCounts("1,2", 2), (std::vector<int>{1, 2}));
  EXPECT_EQ(ParseThreadCounts("8,1,4,2", 16), (std::vector<int>{1, 2, 4, 8}));
  EXPECT_EQ(ParseThreadCounts("2", 2), (std::vector<int>{2}));
}

TEST(BenchRowTest, ABadThreadListSaysWhatIsWrong) {
  for (const char* text : {"", "0", "-1", "1,,2", "1,x", "2.5", "1,2,"}) {
    EXPECT_NE(ErrorOf(text, 4).find("separated by commas"), std::string::npos) << text;
  }
  const std::string too_many = ErrorOf("1,2,4", 2);
  EXPECT_NE(too_many.find("names 4 threads"), std::string::npos) << too_many;
  EXPECT_NE(too_many.find("2 CPUs (its affinity mask)"), std::string::npos) << too_many;
  EXPECT_NE(ErrorOf("4", 1).find("1 CPU (its"), std::string::npos);
  EXPECT_NE(ErrorOf("1,2,1", 4).find("names the count 1 twice"), std::string::npos);
}

}  // namespace
}  // namespace cher::bench
