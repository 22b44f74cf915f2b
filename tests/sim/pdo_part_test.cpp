// sim::Pdo alone: the CiA 301 rules for writing the PDO objects (mapping limits, COB-IDs,
// transmission types) and RPDO reception, on a dictionary with the PDO objects and a few
// mappable entries, without a drive behind it.

#include <gtest/gtest.h>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/cob_id.hpp"
#include "gantry/sim/pdo.hpp"

namespace gantry::sim {
namespace {

namespace od = canopen::od;
namespace sdo_abort = canopen::sdo_abort;
constexpr std::uint8_t kNode = 3;

class PdoPartTest : public ::testing::Test {
 protected:
  PdoPartTest() {
    Pdo::add_objects(dict, kNode);
    dict.add(od::kControlword, 0, DataType::kU16, Access::kReadWrite, 0, 0, 0xFFFF, kRpdo);
    dict.add(od::kStatusword, 0, DataType::kU16, Access::kReadOnly, 0, 0, 0xFFFF, kTpdo);
    dict.add(od::kTargetPosition, 0, DataType::kI32, Access::kReadWrite, 0, INT32_MIN, INT32_MAX,
             kAnyPdo);
    dict.add(od::kPositionActual, 0, DataType::kI32, Access::kReadOnly, 0, INT32_MIN, INT32_MAX,
             kTpdo);
  }
  std::uint32_t check(std::uint16_t index, std::uint8_t sub, std::int64_t value,
                      bool operational = false) {
    const Entry* e = dict.find(index, sub);
    EXPECT_NE(e, nullptr);
    return e ? pdo.validate_write(*e, value, operational) : 0;
  }
  void disable_rpdo1() { dict.set(canopen::rpdo_communication(0), 1, 0x80000000u | 0x203); }

  ObjectDictionary dict;
  Pdo pdo{dict};
};

TEST_F(PdoPartTest, MappingIsRefusedWhileThePdoIsValidOrTheNodeOperational) {
  const std::uint16_t map = canopen::rpdo_mapping(0);
  EXPECT_EQ(check(map, 0, 0), sdo_abort::kWrongDeviceState);  // RPDO1 is valid by default
  disable_rpdo1();
  EXPECT_EQ(check(map, 0, 0), 0u);
  EXPECT_EQ(check(map, 0, 0, true), sdo_abort::kWrongDeviceState);
  // Entries change only with sub 0 = 0.
  EXPECT_EQ(check(map, 3, canopen::pdo_mapping_entry(od::kControlword, 0, 16)),
            sdo_abort::kWrongDeviceState);
  dict.set(map, 0, 0);
  EXPECT_EQ(check(map, 3, canopen::pdo_mapping_entry(od::kControlword, 0, 16)), 0u);
}

TEST_F(PdoPartTest, MappingEntriesMustExistFitTheDirectionAndTheirSize) {
  disable_rpdo1();
  const std::uint16_t map = canopen::rpdo_mapping(0);
  dict.set(map, 0, 0);
  EXPECT_EQ(check(map, 1, canopen::pdo_mapping_entry(od::kStatusword, 0, 16)),
            sdo_abort::kCannotBeMapped);  // a TPDO object in a RPDO
  EXPECT_EQ(check(map, 1, canopen::pdo_mapping_entry(od::kControlword, 0, 32)),
            sdo_abort::kCannotBeMapped);  // the wrong length
  EXPECT_EQ(check(map, 1, canopen::pdo_mapping_entry(0x6FFF, 0, 16)), sdo_abort::kCannotBeMapped);
  EXPECT_EQ(check(map, 1, 0), 0u);  // clearing an entry is always allowed
}

TEST_F(PdoPartTest, AMappingLongerThanEightBytesIsRefused) {
  disable_rpdo1();
  const std::uint16_t map = canopen::rpdo_mapping(0);
  dict.set(map, 0, 0);
  for (std::uint8_t s = 1; s <= 3; ++s) {
    dict.set(map, s, canopen::pdo_mapping_entry(od::kTargetPosition, 0, 32));
  }
  EXPECT_EQ(check(map, 0, 2), 0u);  // 64 bits: fits
  EXPECT_EQ(check(map, 0, 3), sdo_abort::kPdoLengthExceeded);
  dict.set(map, 3, 0);
  EXPECT_EQ(check(map, 0, 3), sdo_abort::kCannotBeMapped);  // an empty entry inside sub 0
}

TEST_F(PdoPartTest, CobIdAndTransmissionTypeRules) {
  const std::uint16_t comm = canopen::tpdo_communication(0);
  EXPECT_EQ(check(comm, 1, 0x185), sdo_abort::kValueRange);  // valid PDO: no new COB-ID
  EXPECT_EQ(check(comm, 1, 0x80000000u | 0x185), 0u);        // disabling it is fine
  EXPECT_EQ(check(comm, 1, canopen::kPdoCobIdExtended | 0x183), sdo_abort::kValueRange);
  EXPECT_EQ(check(comm, 1, 0x80000000u), sdo_abort::kValueRange);  // identifier 0
  EXPECT_EQ(check(comm, 2, 240), 0u);
  EXPECT_EQ(check(comm, 2, 241), sdo_abort::kValueRange);
  EXPECT_EQ(check(comm, 2, 253), sdo_abort::kValueRange);
  EXPECT_EQ(check(comm, 2, 254), 0u);
  EXPECT_EQ(check(comm, 3, 10), sdo_abort::kValueRange);  // inhibit time of a valid PDO
}

TEST_F(PdoPartTest, ReceptionNeedsOperationalAndTheMappedLength) {
  auto frame = [](std::uint32_t id, std::uint8_t len) {
    can::Frame f;
    f.id = id;
    f.len = len;
    return f;
  };
  const can::Frame short_frame = frame(0x203, 5);
  const can::Frame full = frame(0x203, 6);
  const can::Frame other = frame(0x303, 8);  // RPDO2 is disabled
  EXPECT_EQ(pdo.receive(full, false), Pdo::Received::kIgnored);
  EXPECT_EQ(pdo.receive(short_frame, true), Pdo::Received::kTooShort);
  EXPECT_EQ(pdo.receive(full, true), Pdo::Received::kBuffered);
  EXPECT_EQ(pdo.receive(other, true), Pdo::Received::kNotPdo);
}

}  // namespace
}  // namespace gantry::sim
