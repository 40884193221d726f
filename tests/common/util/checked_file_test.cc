#include "common/util/checked_file.h"

#include <gtest/gtest.h>

#include <string>

#include "common/util/check.h"

namespace cher {
namespace {

std::string Sample() {
  const std::string core(1000, 'c'), process = "process-part";
  return EncodeSections({{"learner-core", core}, {"learner-process", process}});
}

TEST(CheckedFileTest, SectionsRoundTripAsViewsIntoTheBytes) {
  const std::string bytes = Sample();
  ASSERT_TRUE(IsCheckedFile(bytes));
  const auto sections = DecodeSections(bytes, "sample");
  ASSERT_EQ(sections.size(), 2u);
  EXPECT_EQ(sections[0].name, "learner-core");
  EXPECT_EQ(sections[0].bytes, std::string(1000, 'c'));
  EXPECT_EQ(SectionNamed(sections, "learner-process", "sample").bytes, "process-part");
  EXPECT_GE(sections[1].bytes.data(), bytes.data());
  EXPECT_LT(sections[1].bytes.data(), bytes.data() + bytes.size());
  EXPECT_THROW(SectionNamed(sections, "missing", "sample"), Error);
}

TEST(CheckedFileTest, EveryChangedByteIsRefusedNamingTheFile) {
  const std::string clean = Sample();
  for (size_t at = 0; at < clean.size(); ++at) {
    std::string bytes = clean;
    bytes[at] = static_cast<char>(bytes[at] ^ 0x01);
    try {
      DecodeSections(bytes, "ckpt");
      FAIL() << "a flip at byte " << at << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("ckpt"), std::string::npos) << e.what();
    }
  }
}

TEST(CheckedFileTest, TruncationAndTrailingBytesAreRefused) {
  const std::string clean = Sample();
  for (size_t keep : {size_t{0}, size_t{10}, size_t{30}, clean.size() / 2, clean.size() - 1}) {
    EXPECT_THROW(DecodeSections(clean.substr(0, keep), "ckpt"), Error) << keep;
  }
  EXPECT_THROW(DecodeSections(clean + "x", "ckpt"), Error);
  try {
    DecodeSections(clean.substr(0, clean.size() / 2), "ckpt");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(CheckedFileTest, AViewStreamReadsAndSeeksWithoutACopy) {
  const std::string text = "0123456789";
  ViewStream in(text);
  char c = 0;
  in.get(c);
  EXPECT_EQ(c, '0');
  const auto at = in.tellg();
  in.seekg(5);
  in.get(c);
  EXPECT_EQ(c, '5');
  in.seekg(at);
  in.get(c);
  EXPECT_EQ(c, '1');
  char rest[16] = {};
  in.read(rest, 16);
  EXPECT_EQ(std::string(rest), "23456789");
  EXPECT_TRUE(in.eof());
}

}  // namespace
}  // namespace cher
