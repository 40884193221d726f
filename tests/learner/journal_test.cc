// Tests the journal's seals (transport/event_log.cc) through the learner's own writer
// (learner/run_files.cc): verification, each kind of damage, the torn tail a kill leaves and its
// cut on reopening, and logs written without seals.
#include <lcm/eventlog.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "common/transport/event_log.h"
#include "common/util/check.h"
#include "learner/run_files.h"

namespace cher::learner {
namespace {

namespace fs = std::filesystem;
using transport::LogDamage;
using transport::LogReader;

class JournalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("cher-journal-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    path_ = (dir_ / "journal.lcm").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // events of 1..n bytes on two channels; returns each event's offset
  std::vector<int64_t> WriteEvents(int n) {
    std::vector<int64_t> offsets;
    Journal journal(path_);
    for (int i = 0; i < n; ++i) {
      journal.Flush();
      offsets.push_back(static_cast<int64_t>(fs::file_size(path_)));
      const std::vector<uint8_t> data(static_cast<size_t>(100 + i), static_cast<uint8_t>(i));
      journal.Write(i % 2 ? "CHER/r/INGEST" : "CHER/r/TRANSITIONS", 1000 + i, data);
    }
    journal.Flush();
    return offsets;
  }

  struct ReadAll {
    int64_t events = 0, sealed = 0, good_bytes = 0;
    std::optional<LogDamage> damage;
  };
  ReadAll Read() const {
    LogReader reader(path_);
    ReadAll out;
    while (const auto event = reader.Next()) {
      EXPECT_NE(event->channel, transport::kSealChannel);
      ++out.events;
    }
    out.sealed = reader.sealed_events();
    out.good_bytes = reader.good_bytes();
    out.damage = reader.damage();
    return out;
  }

  void FlipByte(int64_t offset) {
    std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(offset);
    char c = 0;
    f.get(c);
    f.seekp(offset);
    f.put(static_cast<char>(c ^ 0x10));
  }

  fs::path dir_;
  std::string path_;
};

TEST_F(JournalTest, EveryEventIsSealedAndVerified) {
  WriteEvents(10);
  const ReadAll all = Read();
  EXPECT_EQ(all.events, 10);
  EXPECT_EQ(all.sealed, 10);
  EXPECT_FALSE(all.damage.has_value());
  EXPECT_EQ(all.good_bytes, static_cast<int64_t>(fs::file_size(path_)));
}

TEST_F(JournalTest, AChangedByteIsAChecksumMismatchAtItsEvent) {
  const auto offsets = WriteEvents(10);
  FlipByte(offsets[6] + 60);  // inside event 6's data
  const ReadAll all = Read();
  EXPECT_EQ(all.events, 6);
  ASSERT_TRUE(all.damage.has_value());
  EXPECT_EQ(all.damage->kind, LogDamage::Kind::kChecksum);
  EXPECT_EQ(all.damage->offset, offsets[6]);
  EXPECT_FALSE(all.damage->torn_tail());
  EXPECT_NE(all.damage->reason.find("checksum mismatch"), std::string::npos);
}

TEST_F(JournalTest, EveryByteOfAnEventAndItsSealIsChecked) {
  const auto offsets = WriteEvents(8);
  for (int64_t at = offsets[5]; at < offsets[6]; ++at) {
    FlipByte(at);
    const ReadAll all = Read();
    EXPECT_TRUE(all.damage.has_value()) << "a flip at byte " << at << " went unseen";
    if (all.damage) {
      EXPECT_GE(all.damage->offset, offsets[5]) << at;
    }
    EXPECT_LE(all.events, 5) << at;
    FlipByte(at);  // back
  }
  EXPECT_FALSE(Read().damage.has_value());
}

TEST_F(JournalTest, AKillLeavesATornTailThatReopeningCutsAway) {
  const auto offsets = WriteEvents(10);
  const int64_t whole = static_cast<int64_t>(fs::file_size(path_));
  // every length a kill can leave in the last event and its seal
  for (int64_t cut = offsets[9] + 1; cut < whole; cut += 7) {
    fs::resize_file(path_, cut);
    const ReadAll torn = Read();
    EXPECT_EQ(torn.events, 9) << cut;
    ASSERT_TRUE(torn.damage.has_value()) << cut;
    EXPECT_TRUE(torn.damage->torn_tail()) << cut << ": " << torn.damage->reason;
    EXPECT_EQ(torn.good_bytes, offsets[9]) << cut;
    {
      Journal reopened(path_);
      EXPECT_EQ(reopened.cut_bytes(), cut - offsets[9]);
      EXPECT_EQ(reopened.events_found(), 9);
      reopened.Write("CHER/r/INGEST", 5, std::vector<uint8_t>(3, 1));
    }
    const ReadAll after = Read();
    EXPECT_EQ(after.events, 10) << cut;
    EXPECT_FALSE(after.damage.has_value()) << cut << ": " << after.damage->reason;
    // back to the ten events for the next length
    std::filesystem::remove(path_);
    WriteEvents(10);
  }
}

TEST_F(JournalTest, DamageInsideTheFileIsRefusedNotCut) {
  const auto offsets = WriteEvents(10);
  const auto size = fs::file_size(path_);
  FlipByte(offsets[3] + 50);
  try {
    Journal reopened(path_);
    FAIL() << "a journal damaged inside was opened for appending";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("damaged at byte " + std::to_string(offsets[3])), std::string::npos)
        << what;
    EXPECT_NE(what.find("not at its tail"), std::string::npos) << what;
  }
  EXPECT_EQ(fs::file_size(path_), size);  // nothing cut
}

TEST_F(JournalTest, ALogWithoutSealsReadsAsBefore) {
  lcm_eventlog_t* log = lcm_eventlog_create(path_.c_str(), "w");
  ASSERT_NE(log, nullptr);
  for (int i = 0; i < 4; ++i) {
    std::string channel = "BUS";
    std::vector<uint8_t> data(10, static_cast<uint8_t>(i));
    lcm_eventlog_event_t event{};
    event.eventnum = i;
    event.timestamp = i;
    event.channellen = static_cast<int32_t>(channel.size());
    event.datalen = static_cast<int32_t>(data.size());
    event.channel = channel.data();
    event.data = data.data();
    ASSERT_EQ(lcm_eventlog_write_event(log, &event), 0);
  }
  lcm_eventlog_destroy(log);
  ReadAll all = Read();
  EXPECT_EQ(all.events, 4);
  EXPECT_EQ(all.sealed, 0);
  EXPECT_FALSE(all.damage.has_value());
  // a journal resumed by a sealing learner: the old part unsealed, the new part sealed
  { Journal(path_).Write("CHER/r/INGEST", 9, std::vector<uint8_t>(5, 2)); }
  all = Read();
  EXPECT_EQ(all.events, 5);
  EXPECT_EQ(all.sealed, 1);
  EXPECT_FALSE(all.damage.has_value());
}

TEST_F(JournalTest, AStraySealOrAMissingSealInsideIsDamage) {
  const auto offsets = WriteEvents(4);
  // cut event 2's seal out of the middle: event 2 then has no seal, with event 3 after it
  {
    std::ifstream in(path_, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t event2_end = static_cast<size_t>(offsets[2]) + 28 + 18 + 102;
    const size_t seal_end = static_cast<size_t>(offsets[3]);
    bytes.erase(event2_end, seal_end - event2_end);
    std::ofstream(path_, std::ios::binary | std::ios::trunc) << bytes;
  }
  const ReadAll all = Read();
  EXPECT_EQ(all.events, 2);
  ASSERT_TRUE(all.damage.has_value());
  EXPECT_EQ(all.damage->kind, LogDamage::Kind::kUnsealed);
  EXPECT_FALSE(all.damage->torn_tail());
}

}  // namespace
}  // namespace cher::learner
