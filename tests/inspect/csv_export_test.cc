// Tests inspect/csv_export.cc: one channel of a log as CSV, arrays as lengths or expanded.
#include "inspect/csv_export.h"

#include <unistd.h>

#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/inspect/log_events.h"

namespace cher::inspect {
namespace {

namespace fs = std::filesystem;

constexpr const char* kRun = "point-maze-cher-s1-abc123";

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(CsvExportTest, ScalarsAsColumnsArraysAsLengthsOrElements) {
  const std::string path =
      (fs::temp_directory_path() / ("cher-csv-" + std::to_string(::getpid()) + ".lcm")).string();
  const std::string metrics = transport::ChannelName(kRun, transport::Stream::kMetrics);
  {
    testing::LogWriter log(path);
    log.Write(metrics, transport::Encode(testing::SomeMetrics(kRun, 10)), 1'000);
    log.Write(transport::ChannelName(kRun, transport::Stream::kTransitions),
              transport::Encode(testing::Chunk(kRun, 0, 1, 0)), 1'500);
    Metrics empty = testing::SomeMetrics(kRun, 20);
    empty.names.clear();
    empty.values.clear();
    log.Write(metrics, transport::Encode(empty), 2'000);
  }
  std::ostringstream plain, expanded;
  const ExportCounts dut = ExportChannelCsv(path, metrics, false, plain);
  ExportChannelCsv(path, metrics, true, expanded);
  fs::remove(path);
  EXPECT_EQ(dut.rows, 2);
  EXPECT_EQ(dut.skipped, 0);
  const auto lines = Lines(plain.str());
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0],
            "log_utime,utime,run_id,learner_incarnation,steps,episodes,updates_worker,"
            "updates_manager,weights_version,steps_per_s,updates_per_s,replay_size,lambda,"
            "q_worker,num_values,names,values");
  EXPECT_EQ(lines[1], "1000,0," + std::string(kRun) + ",77,10,0,5,0,0,0,0,0,0.5,0,2,2,2");
  EXPECT_EQ(lines[2], "2000,0," + std::string(kRun) + ",77,20,0,10,0,0,0,0,0,0.5,0,0,0,0");
  const auto wide = Lines(expanded.str());
  ASSERT_EQ(wide.size(), 3u);
  EXPECT_NE(wide[0].find(",names[0],names[1],values[0],values[1]"), std::string::npos) << wide[0];
  EXPECT_NE(wide[1].find(",critic_loss_worker,rss_mb,0.25,100"), std::string::npos) << wide[1];
}

}  // namespace
}  // namespace cher::inspect
