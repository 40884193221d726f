// Tests inspect/action_stats.cc and inspect/csv_export.cc on a sealed journal (as the learner
// writes it: every event followed by its seal) that is bit-flipped or cut: both say where the
// journal stopped and whether that is damage or a torn tail, instead of summarising a prefix as
// the whole.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/config/run_config.h"
#include "common/transport/event_log.h"
#include "inspect/action_stats.h"
#include "inspect/csv_export.h"
#include "inspect/log_summary.h"
#include "tests/inspect/log_events.h"

namespace cher::inspect {
namespace {

namespace fs = std::filesystem;
namespace t = transport;

constexpr const char* kRun = "point-maze-cher-s1-abc123";

// A sealed journal of a point-task run: CONFIG, then 10 chunks. @returns its path; `offsets`
// gets each chunk's byte offset.
std::string WriteSealedJournal(const std::string& name, std::vector<int64_t>* offsets) {
  const std::string path =
      (fs::temp_directory_path() / ("cher-" + name + "-" + std::to_string(::getpid()) + ".lcm"))
          .string();
  const ConfigMessage config = testing::PointTaskConfig(kRun);
  testing::LogWriter log(path);
  int64_t eventnum = 0;
  auto sealed = [&](const std::string& channel, const std::vector<uint8_t>& bytes, int64_t utime) {
    log.Write(channel, bytes, utime);
    log.Write(t::kSealChannel, t::SealFor(eventnum, channel, utime, bytes), utime);
    eventnum += 2;
  };
  sealed(t::ChannelName(kRun, t::Stream::kConfig), t::Encode(config), 1);
  for (int k = 0; k < 10; ++k) {
    offsets->push_back(0);
    sealed(t::ChannelName(kRun, t::Stream::kTransitions), t::Encode(testing::Chunk(kRun, 0, 1, k)),
           10 + k);
    offsets->back() = log.offsets[log.offsets.size() - 2];
  }
  return path;
}

void FlipByte(const std::string& path, int64_t offset) {
  std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
  file.seekg(offset);
  const char c = static_cast<char>(file.get());
  file.seekp(offset);
  file.put(static_cast<char>(c ^ 0x10));
}

TEST(JournalDamageTest, ABitFlipIsDamageAtItsByteNotTheLastChunks) {
  std::vector<int64_t> offsets;
  const std::string path = WriteSealedJournal("flip", &offsets);
  FlipByte(path, offsets[6] + 60);  // inside chunk 6's data
  const ActionStats dut = SummarizeActions(path, 4);
  const ExportCounts exported = [&] {
    std::ostringstream csv;
    return ExportChannelCsv(path, t::ChannelName(kRun, t::Stream::kTransitions), false, csv);
  }();
  fs::remove(path);
  ASSERT_TRUE(dut.damage.has_value());
  EXPECT_FALSE(dut.damage->torn_tail());
  EXPECT_EQ(dut.damage->kind, t::LogDamage::Kind::kChecksum);
  EXPECT_EQ(dut.damage->offset, offsets[6]);
  EXPECT_EQ(dut.chunks, 6);
  const std::string text = FormatActionStats(dut);
  EXPECT_NE(text.find("the log is damaged at byte " + std::to_string(offsets[6])),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("the summary covers only the events before it"), std::string::npos) << text;
  EXPECT_NE(text.find("6 chunks before byte " + std::to_string(offsets[6])), std::string::npos)
      << text;
  ASSERT_TRUE(exported.damage.has_value());
  EXPECT_FALSE(exported.damage->torn_tail());
  EXPECT_EQ(exported.rows, 6);
}

TEST(JournalDamageTest, ATornTailIsSaidToBeWhereTheSummaryStops) {
  std::vector<int64_t> offsets;
  const std::string path = WriteSealedJournal("torn", &offsets);
  fs::resize_file(path, fs::file_size(path) - 7);  // the last seal cut short, as a kill leaves it
  const ActionStats dut = SummarizeActions(path, 4);
  fs::remove(path);
  ASSERT_TRUE(dut.damage.has_value());
  EXPECT_TRUE(dut.damage->torn_tail());
  EXPECT_EQ(dut.damage->offset, offsets[9]);
  EXPECT_EQ(dut.chunks, 9);
  const std::string text = FormatActionStats(dut);
  EXPECT_NE(text.find("the log is cut at byte " + std::to_string(offsets[9])), std::string::npos)
      << text;
  EXPECT_NE(text.find("the summary stops there"), std::string::npos) << text;
}

TEST(JournalDamageTest, AWholeJournalSaysNothingOfDamage) {
  std::vector<int64_t> offsets;
  const std::string path = WriteSealedJournal("whole", &offsets);
  const ActionStats dut = SummarizeActions(path, 4);
  fs::remove(path);
  EXPECT_FALSE(dut.damage.has_value());
  EXPECT_EQ(dut.chunks, 10);
  EXPECT_EQ(FormatActionStats(dut).find("byte"), std::string::npos);
}

}  // namespace
}  // namespace cher::inspect
