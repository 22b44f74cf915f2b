// RPDO1 packing and TPDO1 parsing, byte for byte, and the mapping entries.
#include "gantry/canopen/pdo.hpp"

#include <gtest/gtest.h>

namespace gantry::canopen {
namespace {

TEST(Pdo, MappingEntries) {
  EXPECT_EQ(pdo_mapping_entry(0x6040, 0, 16), 0x60400010u);
  EXPECT_EQ(pdo_mapping_entry(0x607A, 0, 32), 0x607A0020u);
  EXPECT_EQ(pdo_mapping_entry(0x6041, 0, 16), 0x60410010u);
  EXPECT_EQ(pdo_mapping_entry(0x6064, 0, 32), 0x60640020u);
  EXPECT_EQ(pdo_mapping_entry(0x2001, 3, 8), 0x20010308u);
}

TEST(Pdo, ObjectsAndCobIds) {
  EXPECT_EQ(rpdo_communication(0), 0x1400);
  EXPECT_EQ(rpdo_mapping(3), 0x1603);
  EXPECT_EQ(tpdo_communication(2), 0x1802);
  EXPECT_EQ(tpdo_mapping(0), 0x1A00);
  EXPECT_EQ(rpdo_cob_id(0, 3), 0x203u);
  EXPECT_EQ(rpdo_cob_id(3, 3), 0x503u);
  EXPECT_EQ(tpdo_cob_id(1, 0x10), 0x290u);
}

TEST(Pdo, Rpdo1IsControlwordThenTargetLittleEndian) {
  const can::Frame f = pack_rpdo1(2, 0x000F, 0x12345678);
  EXPECT_EQ(f.id, 0x202u);
  EXPECT_EQ(f.len, 6);
  const std::uint8_t expected[] = {0x0F, 0x00, 0x78, 0x56, 0x34, 0x12};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.data[i], expected[i]) << i;
}

TEST(Pdo, Rpdo1NegativeTarget) {
  const can::Frame f = pack_rpdo1(1, 0x0006, -2);
  const std::uint8_t expected[] = {0x06, 0x00, 0xFE, 0xFF, 0xFF, 0xFF};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.data[i], expected[i]) << i;
}

TEST(Pdo, Tpdo1Parsing) {
  can::Frame f;
  f.id = 0x183;
  f.len = 6;
  const std::uint8_t b[] = {0x37, 0x12, 0x00, 0xFF, 0xFF, 0xFF};  // 0x1237, -256
  for (int i = 0; i < 6; ++i) f.data[i] = b[i];
  auto fb = parse_tpdo1(f, 3);
  ASSERT_TRUE(fb);
  EXPECT_EQ(fb->statusword, 0x1237);
  EXPECT_EQ(fb->position_actual, -256);
  EXPECT_FALSE(parse_tpdo1(f, 2));  // another node's TPDO
  f.len = 5;
  EXPECT_FALSE(parse_tpdo1(f, 3));  // too short: never guessed at
  f.len = 6;
  f.rtr = true;
  EXPECT_FALSE(parse_tpdo1(f, 3));
}

TEST(Pdo, RoundTrip) {
  for (std::int32_t v : {0, 1, -1, 2147483647, -2147483647 - 1, 123456}) {
    can::Frame f = pack_rpdo1(5, 0x1F, v);
    f.id = 0x185;  // same layout as TPDO1
    auto fb = parse_tpdo1(f, 5);
    ASSERT_TRUE(fb);
    EXPECT_EQ(fb->position_actual, v);
    EXPECT_EQ(fb->statusword, 0x1F);
  }
}

}  // namespace
}  // namespace gantry::canopen
