// Tests common/nn/serialize.cc.
#include "common/nn/serialize.h"

#include <bit>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/mlp.h"
#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::nn {
namespace {

TEST(SerializeTest, BytesAreLittleEndianBinary32) {
  const std::vector<float> values = {1.0f, -2.5f};
  const std::vector<uint8_t> bytes = FloatsToLeBytes(values);
  // 1.0f = 0x3F800000, −2.5f = 0xC0200000, least significant byte first
  const std::vector<uint8_t> expected = {0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x20, 0xC0};
  EXPECT_EQ(bytes, expected);
}

TEST(SerializeTest, RoundTripIsBitExact) {
  std::vector<float> values = {0.0f,
                               -0.0f,
                               std::numeric_limits<float>::denorm_min(),
                               std::numeric_limits<float>::max(),
                               -std::numeric_limits<float>::infinity(),
                               std::bit_cast<float>(0x7FC01234u),  // a NaN with a payload
                               std::bit_cast<float>(0xFF800001u)};
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) values.push_back(static_cast<float>(rng.Normal(0.0, 10.0)));
  std::vector<uint8_t> bytes = {0xAB};  // appending keeps what was there
  AppendFloatsLe(values, &bytes);
  ASSERT_EQ(bytes.size(), 1 + 4 * values.size());
  EXPECT_EQ(bytes[0], 0xAB);
  std::vector<float> back(values.size());
  LeBytesToFloats(std::span<const uint8_t>(bytes).subspan(1), back);
  EXPECT_EQ(std::memcmp(back.data(), values.data(), 4 * values.size()), 0);
}

TEST(SerializeTest, NetworkParamsRoundTripIntoAnotherNetwork) {
  MlpShape shape;
  shape.input_dim = 7;
  shape.output_dim = 3;
  Mlp source(shape), dut(shape);
  Rng rng(4);
  source.Initialize(rng);
  const std::vector<uint8_t> bytes =
      FloatsToLeBytes(std::span<const float>(source.params().data(), source.params().size()));
  std::vector<float> flat(dut.num_params());
  LeBytesToFloats(bytes, flat);
  dut.SetParams(flat);
  EXPECT_EQ(std::memcmp(dut.params().data(), source.params().data(), 4 * flat.size()), 0);
}

TEST(SerializeTest, WrongByteCountThrows) {
  std::vector<uint8_t> bytes(7);
  std::vector<float> values(2);
  try {
    LeBytesToFloats(bytes, values);
    ADD_FAILURE() << "expected cher::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expects 8 bytes for 2 floats, got 7"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cher::nn
