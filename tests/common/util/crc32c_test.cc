#include "common/util/crc32c.h"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

namespace cher {
namespace {

TEST(Crc32cTest, MatchesTheStandardCheckValues) {
  // RFC 3720 (iSCSI) B.4 and the usual "123456789" check value of CRC-32C
  EXPECT_EQ(Crc32c(std::string_view("123456789")), 0xE3069283u);
  EXPECT_EQ(Crc32c(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(Crc32c(std::string(32, '\xff')), 0x62A8AB43u);
  EXPECT_EQ(Crc32c(std::string_view("")), 0u);
}

TEST(Crc32cTest, ExtendingEqualsOnePassAndBothFormsAgree) {
  std::mt19937 gen(7);
  std::vector<uint8_t> bytes(1013);
  for (auto& b : bytes) b = static_cast<uint8_t>(gen());
  const std::span<const uint8_t> all(bytes);
  const uint32_t whole = Crc32c(all);
  for (size_t cut : {size_t{0}, size_t{1}, size_t{7}, size_t{8}, size_t{500}, bytes.size()}) {
    EXPECT_EQ(Crc32c(all.subspan(cut), Crc32c(all.first(cut))), whole) << cut;
  }
  for (size_t n = 0; n <= 40; ++n) {
    EXPECT_EQ(Crc32c(all.first(n)), internal::Crc32cPortable(all.first(n), 0)) << n;
  }
  EXPECT_EQ(whole, internal::Crc32cPortable(all, 0));
}

TEST(Crc32cTest, EveryFlippedBitChangesTheValue) {
  std::vector<uint8_t> bytes(64, 0x5A);
  const uint32_t clean = Crc32c(std::span<const uint8_t>(bytes));
  for (size_t bit = 0; bit < bytes.size() * 8; ++bit) {
    bytes[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_NE(Crc32c(std::span<const uint8_t>(bytes)), clean) << bit;
    bytes[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
  }
}

}  // namespace
}  // namespace cher
