// Tests inspect/log_summary.cc and inspect/log_reader.cc on logs written with LCM's own writer.
#include "inspect/log_summary.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "tests/inspect/log_events.h"

namespace cher::inspect {
namespace {

namespace fs = std::filesystem;
using testing::Chunk;
using testing::LogWriter;
using testing::SomeMetrics;

constexpr const char* kRun = "point-maze-cher-s1-abc123";

std::string TempLog(const std::string& name) {
  return (fs::temp_directory_path() /
          ("cher-inspect-" + name + "-" + std::to_string(::getpid()) + ".lcm"))
      .string();
}

std::string Channel(transport::Stream stream) { return transport::ChannelName(kRun, stream); }

// actor 0: seqs 0 1 3 4 of one incarnation, then a restart; actor 1: 0 2 1 (reordered) 2 (dup)
LogWriter& WriteRun(LogWriter& log) {
  const std::string tr = Channel(transport::Stream::kTransitions);
  int64_t utime = 1'000'000;
  for (int64_t seq : {0, 1, 3, 4})
    log.Write(tr, transport::Encode(Chunk(kRun, 0, 11, seq)), utime += 100'000);
  log.Write(tr, transport::Encode(Chunk(kRun, 0, 22, 0)), utime += 100'000);
  for (int64_t seq : {0, 2, 1, 2})
    log.Write(tr, transport::Encode(Chunk(kRun, 1, 33, seq)), utime += 100'000);
  log.Write(Channel(transport::Stream::kMetrics), transport::Encode(SomeMetrics(kRun, 10)),
            utime += 100'000);
  log.Write(Channel(transport::Stream::kMetrics), transport::Encode(SomeMetrics(kRun, 20)),
            utime += 100'000);
  return log;
}

const ChunkStream& StreamOf(const LogSummary& s, int32_t actor, int64_t incarnation) {
  for (const ChunkStream& c : s.streams) {
    if (c.actor_id == actor && c.incarnation == incarnation) return c;
  }
  ADD_FAILURE() << "no stream " << actor << "/" << incarnation;
  static const ChunkStream kNone;
  return kNone;
}

TEST(LogSummaryTest, CountsStreamsGapsRestartsAndChannels) {
  const std::string path = TempLog("counts");
  {
    LogWriter log(path);
    WriteRun(log);
  }
  const LogSummary dut = SummarizeLog(path);
  fs::remove(path);
  EXPECT_FALSE(dut.damage.has_value());
  EXPECT_EQ(dut.events, 11);
  ASSERT_EQ(dut.streams.size(), 3u);
  EXPECT_EQ(StreamOf(dut, 0, 11).chunks, 4);
  EXPECT_EQ(StreamOf(dut, 0, 11).gaps, 1);  // seq 2 never heard
  EXPECT_EQ(StreamOf(dut, 0, 11).steps, 20);
  EXPECT_EQ(StreamOf(dut, 0, 22).chunks, 1);
  EXPECT_EQ(StreamOf(dut, 1, 33).chunks, 3);
  EXPECT_EQ(StreamOf(dut, 1, 33).gaps, 0);  // seq 1 came late but came
  EXPECT_EQ(StreamOf(dut, 1, 33).reordered, 1);
  EXPECT_EQ(StreamOf(dut, 1, 33).duplicates, 1);
  EXPECT_EQ(dut.restarts.at(0), 1);
  EXPECT_EQ(dut.restarts.at(1), 0);
  const ChannelSummary& metrics = dut.channels.at(Channel(transport::Stream::kMetrics));
  EXPECT_EQ(metrics.messages, 2);
  EXPECT_EQ(metrics.type, "lcmt_metrics");
  EXPECT_EQ(dut.learner_incarnations, std::vector<int64_t>{77});
  const nlohmann::json json = ToJson(dut);
  EXPECT_EQ(json["channels"][Channel(transport::Stream::kTransitions)]["messages"], 9);
  EXPECT_NEAR(
      json["channels"][Channel(transport::Stream::kTransitions)]["rate_per_s"].get<double>(), 10.0,
      1e-9);
  EXPECT_TRUE(json["complete"].get<bool>());
}

TEST(LogSummaryTest, TruncatedLogIsReadUpToTheDamage) {
  const std::string path = TempLog("truncated");
  std::vector<int64_t> offsets;
  {
    LogWriter log(path);
    WriteRun(log);
    offsets = log.offsets;
  }
  // cut the last event in half
  const auto size = fs::file_size(path);
  fs::resize_file(path, (offsets.back() + size) / 2);
  const LogSummary dut = SummarizeLog(path);
  fs::remove(path);
  ASSERT_TRUE(dut.damage.has_value());
  EXPECT_EQ(dut.events, 10);
  EXPECT_EQ(dut.damage->offset, offsets.back());
  EXPECT_NE(dut.damage->reason.find("truncated"), std::string::npos) << dut.damage->reason;
  EXPECT_EQ(dut.channels.at(Channel(transport::Stream::kMetrics)).messages, 1);
  EXPECT_FALSE(ToJson(dut)["complete"].get<bool>());
  EXPECT_NE(ToText(dut).find("STOPPED at byte " + std::to_string(offsets.back())),
            std::string::npos);
}

TEST(LogSummaryTest, CorruptedHeadersStopTheReadWhereTheyAre) {
  struct Damage {
    const char* what;
    int64_t header_byte;  // from the event's start
    std::vector<uint8_t> bytes;
    const char* reason;
  };
  const std::vector<Damage> damages = {
      {"sync word", 0, {0x12, 0x34, 0x56, 0x78}, "sync word"},
      {"negative data length", 24, {0xff, 0xff, 0xff, 0xf0}, "negative"},
      {"huge data length", 24, {0x7f, 0xff, 0xff, 0xff}, "truncated"},
      {"channel length", 20, {0x00, 0x01, 0x00, 0x00}, "channel length"},
  };
  for (const Damage& damage : damages) {
    const std::string path = TempLog("corrupted");
    std::vector<int64_t> offsets;
    {
      LogWriter log(path);
      WriteRun(log);
      offsets = log.offsets;
    }
    {
      std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
      file.seekp(offsets[5] + damage.header_byte);
      file.write(reinterpret_cast<const char*>(damage.bytes.data()),
                 static_cast<std::streamsize>(damage.bytes.size()));
    }
    const LogSummary dut = SummarizeLog(path);
    fs::remove(path);
    ASSERT_TRUE(dut.damage.has_value()) << damage.what;
    EXPECT_EQ(dut.events, 5) << damage.what;
    EXPECT_EQ(dut.damage->offset, offsets[5]) << damage.what;
    EXPECT_NE(dut.damage->reason.find(damage.reason), std::string::npos)
        << damage.what << ": " << dut.damage->reason;
  }
}

TEST(LogSummaryTest, OtherTypeVersionsAreReportedPerChannel) {
  const std::string path = TempLog("fingerprint");
  {
    LogWriter log(path);
    WriteRun(log);
    // METRICS of another version of the types: a different fingerprint, same body
    std::vector<uint8_t> other = transport::Encode(SomeMetrics(kRun, 30));
    other[7] ^= 0x5a;
    log.Write(Channel(transport::Stream::kMetrics), other, 5'000'000);
    log.Write(Channel(transport::Stream::kMetrics), other, 5'100'000);
    // a heartbeat's bytes on CONTROL: a known type on the wrong channel
    Heartbeat hb;
    hb.run_id = kRun;
    hb.role = "actor";
    hb.state = "running";
    log.Write(Channel(transport::Stream::kControl), transport::Encode(hb), 5'200'000);
  }
  const LogSummary dut = SummarizeLog(path);
  fs::remove(path);
  EXPECT_FALSE(dut.damage.has_value());
  const ChannelSummary& metrics = dut.channels.at(Channel(transport::Stream::kMetrics));
  EXPECT_EQ(metrics.messages, 4);
  EXPECT_EQ(metrics.fingerprint_mismatch, 2);
  EXPECT_NE(metrics.first_rejection.find("fingerprint"), std::string::npos);
  const ChannelSummary& control = dut.channels.at(Channel(transport::Stream::kControl));
  EXPECT_EQ(control.fingerprint_mismatch, 1);
  EXPECT_NE(control.first_rejection.find("lcmt_heartbeat"), std::string::npos)
      << control.first_rejection;
  EXPECT_EQ(dut.channels.at(Channel(transport::Stream::kTransitions)).fingerprint_mismatch, 0);
  EXPECT_EQ(ToJson(dut)["channels"][Channel(transport::Stream::kMetrics)]["fingerprint_mismatch"],
            2);
}

TEST(LogSummaryTest, MissingFileThrows) {
  EXPECT_THROW(SummarizeLog("/nonexistent/cher.lcm"), cher::Error);
}

}  // namespace
}  // namespace cher::inspect
