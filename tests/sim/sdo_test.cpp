// SDO server: expedited transfers, segmented upload, and each abort path.
#include <string>

#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

TEST(SdoServer, GoldenVectorsFromTheDesign) {
  Bench b(Bench::make_config(5));
  b.take();
  // Write 0x1017 = 4000 -> 60 17 10 00 00 00 00 00.
  const can::Frame w = b.sdo({0x2B, 0x17, 0x10, 0x00, 0xA0, 0x0F, 0x00, 0x00});
  EXPECT_EQ(w, make_frame(0x585, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(b.drive.dictionary().get(0x1017, 0), 4000);
  // Read 0x1018 sub 1 with an expedited 4-byte reply (command 0x43).
  const can::Frame r = b.sdo({0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0});
  EXPECT_EQ(r.data[0], 0x43);
  EXPECT_EQ(can::get_u16(&r.data[1]), 0x1018);
  EXPECT_EQ(r.data[3], 1);
}

TEST(SdoServer, ExpeditedUploadUsesTheObjectsSize) {
  Bench b;
  EXPECT_EQ(b.sdo({0x40, 0x00, 0x10, 0, 0, 0, 0, 0}).data[0], 0x43);  // U32
  EXPECT_EQ(b.read(0x1000, 0).value, 0x00020192);
  EXPECT_EQ(b.sdo({0x40, 0x41, 0x60, 0, 0, 0, 0, 0}).data[0], 0x4B);  // U16
  EXPECT_EQ(b.sdo({0x40, 0x61, 0x60, 0, 0, 0, 0, 0}).data[0], 0x4F);  // I8
  EXPECT_EQ(b.read(0x1018, 0).value, 4);
}

TEST(SdoServer, ExpeditedDownloadOfEachSizeAndSignedValues) {
  Bench b;
  EXPECT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  EXPECT_EQ(b.read(0x6061, 0).value, 8);  // modes display follows
  EXPECT_EQ(b.write(0x6066, 0, 250, 2), 0u);
  EXPECT_EQ(b.read(0x6066, 0).value, 250);
  EXPECT_EQ(b.write(0x607A, 0, static_cast<std::uint32_t>(-12345), 4), 0u);
  EXPECT_EQ(b.drive.target_position(), -12345);
  // Size not indicated (0x22): the object's own size is used.
  b.take();
  b.receive(make_frame(0x605, {0x22, 0x65, 0x60, 0, 0x10, 0x27, 0, 0}));
  EXPECT_EQ(with_id(b.take(), 0x585).at(0).data[0], 0x60);
  EXPECT_EQ(b.drive.dictionary().get(0x6065, 0), 10000);
  // 60C2 sub 2 is signed: -3 travels as 0xFD.
  EXPECT_EQ(b.write(0x60C2, 2, 0xFD, 1), 0u);
  EXPECT_EQ(b.drive.dictionary().get(0x60C2, 2), -3);
}

TEST(SdoServer, SegmentedUploadOfTheDeviceName) {
  DriveConfig c = Bench::make_config();
  c.device_name = "gantry-sim axis drive";  // 21 bytes: 3 segments of 7
  Bench b(c);
  const can::Frame init = b.sdo({0x40, 0x08, 0x10, 0, 0, 0, 0, 0});
  ASSERT_EQ(init.data[0], 0x41);
  EXPECT_EQ(can::get_u32(&init.data[4]), c.device_name.size());
  std::string got;
  std::uint8_t toggle = 0;
  for (int seg = 0; seg < 10; ++seg) {
    const can::Frame s = b.sdo({static_cast<std::uint8_t>(0x60 | toggle), 0, 0, 0, 0, 0, 0, 0});
    ASSERT_NE(s.data[0], 0x80) << "aborted with " << std::hex << Bench::abort_code(s);
    EXPECT_EQ(s.data[0] & 0x10, toggle);
    const std::size_t n = 7 - ((s.data[0] >> 1) & 7);
    got.append(reinterpret_cast<const char*>(&s.data[1]), n);
    toggle ^= 0x10;
    if (s.data[0] & 1) break;
  }
  EXPECT_EQ(got, c.device_name);
  // The transfer is over: another segment request is out of place.
  EXPECT_EQ(Bench::abort_code(b.sdo({0x60, 0, 0, 0, 0, 0, 0, 0})), sdo_abort::kCommandUnknown);
}

TEST(SdoServer, SegmentedUploadLastSegmentCarriesTheRemainder) {
  DriveConfig c = Bench::make_config();
  c.device_name = "ninechars";  // 7 + 2
  Bench b(c);
  ASSERT_EQ(b.sdo({0x40, 0x08, 0x10, 0, 0, 0, 0, 0}).data[0], 0x41);
  EXPECT_EQ(b.sdo({0x60, 0, 0, 0, 0, 0, 0, 0}).data[0], 0x00);  // 7 bytes, more to come
  const can::Frame last = b.sdo({0x70, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(last.data[0], 0x10 | (5 << 1) | 1);
  EXPECT_EQ(last.data[1], 'r');
  EXPECT_EQ(last.data[2], 's');
}

TEST(SdoServer, SegmentedDownload) {
  Bench b;
  // 0x607A = -2 (4 bytes) in one segment of 4 bytes (n = 3 bytes without data), last.
  ASSERT_EQ(b.sdo({0x21, 0x7A, 0x60, 0x00, 4, 0, 0, 0}).data[0], 0x60);
  EXPECT_EQ(b.drive.target_position(), 0) << "nothing is written before the data";
  EXPECT_EQ(b.sdo({0x00 | (3 << 1) | 1, 0xFE, 0xFF, 0xFF, 0xFF, 0, 0, 0}).data[0], 0x20);
  EXPECT_EQ(b.drive.target_position(), -2);
  // Two segments, size not indicated, toggle alternating: 0x6065 = 0x00012345.
  ASSERT_EQ(b.sdo({0x20, 0x65, 0x60, 0x00, 0, 0, 0, 0}).data[0], 0x60);
  EXPECT_EQ(b.sdo({0x00 | (5 << 1), 0x45, 0x23, 0, 0, 0, 0, 0}).data[0], 0x20);
  EXPECT_EQ(b.sdo({0x10 | (5 << 1) | 1, 0x01, 0x00, 0, 0, 0, 0, 0}).data[0], 0x30);
  EXPECT_EQ(b.drive.dictionary().get(0x6065, 0), 0x00012345);
}

TEST(SdoServer, SegmentedDownloadAborts) {
  Bench b;
  // Size indicated that does not fit the object: refused at the initiate.
  EXPECT_EQ(Bench::abort_code(b.sdo({0x21, 0x7A, 0x60, 0, 7, 0, 0, 0})),
            sdo_abort::kLengthMismatch);
  EXPECT_EQ(Bench::abort_code(b.sdo({0x21, 0x41, 0x60, 0, 2, 0, 0, 0})), sdo_abort::kReadOnly);
  EXPECT_EQ(Bench::abort_code(b.sdo({0x21, 0x08, 0x10, 0, 30, 0, 0, 0})), sdo_abort::kReadOnly);
  // Too little data for the object.
  ASSERT_EQ(b.sdo({0x20, 0x7A, 0x60, 0, 0, 0, 0, 0}).data[0], 0x60);
  EXPECT_EQ(Bench::abort_code(b.sdo({0x00 | (5 << 1) | 1, 1, 2, 0, 0, 0, 0, 0})),
            sdo_abort::kLengthMismatch);
  // Wrong toggle.
  ASSERT_EQ(b.sdo({0x20, 0x7A, 0x60, 0, 0, 0, 0, 0}).data[0], 0x60);
  EXPECT_EQ(Bench::abort_code(b.sdo({0x10 | (3 << 1) | 1, 1, 2, 3, 4, 0, 0, 0})),
            sdo_abort::kToggleBit);
  // Value range checked at the end: 0x6007 = 9.
  ASSERT_EQ(b.sdo({0x21, 0x07, 0x60, 0, 2, 0, 0, 0}).data[0], 0x60);
  EXPECT_EQ(Bench::abort_code(b.sdo({0x00 | (5 << 1) | 1, 9, 0, 0, 0, 0, 0, 0})),
            sdo_abort::kValueRange);
  EXPECT_EQ(b.drive.dictionary().get(0x6007, 0), 1);
  // More data than any writable object holds.
  ASSERT_EQ(b.sdo({0x20, 0x7A, 0x60, 0, 0, 0, 0, 0}).data[0], 0x60);
  EXPECT_EQ(b.sdo({0x00, 1, 2, 3, 4, 5, 6, 7}).data[0], 0x20);
  EXPECT_EQ(Bench::abort_code(b.sdo({0x10, 1, 2, 3, 4, 5, 6, 7})), sdo_abort::kLengthMismatch);
  // A segment with no transfer running.
  EXPECT_EQ(Bench::abort_code(b.sdo({0x00, 1, 2, 3, 4, 5, 6, 7})), sdo_abort::kCommandUnknown);
}

TEST(SdoServer, ToggleBitErrorAbortsTheUpload) {
  Bench b;
  ASSERT_EQ(b.sdo({0x40, 0x08, 0x10, 0, 0, 0, 0, 0}).data[0], 0x41);
  const can::Frame r = b.sdo({0x70, 0, 0, 0, 0, 0, 0, 0});  // first segment must have toggle 0
  EXPECT_EQ(Bench::abort_code(r), sdo_abort::kToggleBit);
  EXPECT_EQ(can::get_u16(&r.data[1]), 0x1008);
}

TEST(SdoServer, ClientAbortEndsTheTransferWithoutReply) {
  Bench b;
  ASSERT_EQ(b.sdo({0x40, 0x08, 0x10, 0, 0, 0, 0, 0}).data[0], 0x41);
  b.receive(make_frame(0x600u + b.id(), {0x80, 0x08, 0x10, 0, 0, 0, 0x04, 0x05}));
  EXPECT_TRUE(with_id(b.take(), 0x580u + b.id()).empty());
  EXPECT_EQ(Bench::abort_code(b.sdo({0x60, 0, 0, 0, 0, 0, 0, 0})), sdo_abort::kCommandUnknown);
}

TEST(SdoServer, AbortCodes) {
  Bench b;
  // Object does not exist, for read and write.
  EXPECT_EQ(b.read(0x3000, 0).abort, sdo_abort::kObjectDoesNotExist);
  EXPECT_EQ(b.write(0x3000, 0, 1, 1), sdo_abort::kObjectDoesNotExist);
  // Subindex does not exist.
  EXPECT_EQ(b.read(0x1018, 5).abort, sdo_abort::kSubindexDoesNotExist);
  EXPECT_EQ(b.write(0x6040, 1, 1, 2), sdo_abort::kSubindexDoesNotExist);
  // Read-only and constant objects.
  EXPECT_EQ(b.write(0x6041, 0, 0, 2), sdo_abort::kReadOnly);
  EXPECT_EQ(b.write(0x1000, 0, 0, 4), sdo_abort::kReadOnly);
  EXPECT_EQ(b.write(0x6064, 0, 0, 4), sdo_abort::kReadOnly);
  // Length mismatch: 4 bytes into the U16 controlword, 2 into the I32 target.
  EXPECT_EQ(b.write(0x6040, 0, 6, 4), sdo_abort::kLengthMismatch);
  EXPECT_EQ(b.write(0x607A, 0, 6, 2), sdo_abort::kLengthMismatch);
  // Value range.
  EXPECT_EQ(b.write(0x6060, 0, 3, 1), sdo_abort::kValueRange);  // profile velocity: unsupported
  EXPECT_EQ(b.write(0x6007, 0, 4, 2), sdo_abort::kValueRange);  // 0..3
  EXPECT_EQ(b.write(0x605A, 0, 9, 2), sdo_abort::kValueRange);  // 0..8
  EXPECT_EQ(b.write(0x1019, 0, 1, 1), sdo_abort::kValueRange);  // 0 or 2..240
  EXPECT_EQ(b.write(0x1019, 0, 241, 1), sdo_abort::kValueRange);
  EXPECT_EQ(b.write(0x1016, 1, 0x01010064, 4), sdo_abort::kValueRange);  // reserved bits
  EXPECT_EQ(b.write(0x1800, 2, 241, 1), sdo_abort::kValueRange);  // reserved transmission type
  // Nothing of the refused writes stuck.
  EXPECT_EQ(b.drive.dictionary().get(0x6060, 0), 0);
  EXPECT_EQ(b.drive.dictionary().get(0x6007, 0), 1);
  // Unknown command specifiers: block download (6), block upload (5), segment download without
  // an initiate (0), and 7.
  for (std::uint8_t cmd : {0xC0, 0xA0, 0x00, 0xE0}) {
    EXPECT_EQ(Bench::abort_code(b.sdo({cmd, 0x00, 0x10, 0, 0, 0, 0, 0})),
              sdo_abort::kCommandUnknown)
        << "command " << int{cmd};
  }
  // The abort names the object.
  const can::Frame r = b.sdo({0x40, 0x34, 0x12, 0x07, 0, 0, 0, 0});
  EXPECT_EQ(r, make_frame(0x580u + b.id(), {0x80, 0x34, 0x12, 0x07, 0x00, 0x00, 0x02, 0x06}));
}

TEST(SdoServer, PdoMappingAbortCodes) {
  Bench b;
  // Mapping of an enabled PDO: wrong device state.
  EXPECT_EQ(b.write(0x1A00, 0, 0, 1), sdo_abort::kWrongDeviceState);
  EXPECT_EQ(b.write(0x1600, 1, 0x60400010, 4), sdo_abort::kWrongDeviceState);
  // Disable TPDO1; entries still refuse while sub 0 is non-zero.
  ASSERT_EQ(b.write(0x1800, 1, 0x80000185, 4), 0u);
  EXPECT_EQ(b.write(0x1A00, 1, 0x60410010, 4), sdo_abort::kWrongDeviceState);
  ASSERT_EQ(b.write(0x1A00, 0, 0, 1), 0u);
  // Cannot be mapped: missing object, wrong direction, wrong length, a string.
  EXPECT_EQ(b.write(0x1A00, 1, 0x20000010, 4), sdo_abort::kCannotBeMapped);
  EXPECT_EQ(b.write(0x1A00, 1, 0x60400010, 4), sdo_abort::kCannotBeMapped);  // controlword: RPDO only
  EXPECT_EQ(b.write(0x1A00, 1, 0x60410020, 4), sdo_abort::kCannotBeMapped);  // 16-bit object as 32
  EXPECT_EQ(b.write(0x1A00, 1, 0x10080008, 4), sdo_abort::kCannotBeMapped);
  EXPECT_EQ(b.write(0x1A00, 1, 0x10170010, 4), sdo_abort::kCannotBeMapped);  // not mappable at all
  // PDO length exceeded: 32 + 32 + 16 bits.
  ASSERT_EQ(b.write(0x1A00, 1, 0x60640020, 4), 0u);
  ASSERT_EQ(b.write(0x1A00, 2, 0x60F40020, 4), 0u);
  ASSERT_EQ(b.write(0x1A00, 3, 0x60410010, 4), 0u);
  EXPECT_EQ(b.write(0x1A00, 0, 3, 1), sdo_abort::kPdoLengthExceeded);
  // Activating an empty entry: cannot be mapped.
  EXPECT_EQ(b.write(0x1A00, 0, 4, 1), sdo_abort::kCannotBeMapped);
  EXPECT_EQ(b.write(0x1A00, 0, 9, 1), sdo_abort::kValueRange);
  EXPECT_EQ(b.write(0x1A00, 0, 2, 1), 0u);
  // In operational even a disabled PDO's mapping is locked.
  ASSERT_EQ(b.write(0x1A00, 0, 0, 1), 0u);
  b.nmt(0x01, b.id());
  EXPECT_EQ(b.write(0x1A00, 0, 1, 1), sdo_abort::kWrongDeviceState);
}

TEST(SdoServer, PdoCobIdRules) {
  Bench b;
  // Changing the COB-ID of a valid PDO is refused; disabling and changing it is fine.
  EXPECT_EQ(b.write(0x1400, 1, 0x000002AA, 4), sdo_abort::kValueRange);
  EXPECT_EQ(b.write(0x1400, 1, 0x800002AA, 4), 0u);
  EXPECT_EQ(b.write(0x1400, 1, 0x000002AA, 4), 0u);
  // Extended frames and ids above 11 bits are not supported.
  EXPECT_EQ(b.write(0x1401, 1, 0xA0000305, 4), sdo_abort::kValueRange);
  EXPECT_EQ(b.write(0x1401, 1, 0x80000905, 4), sdo_abort::kValueRange);
}

TEST(SdoServer, AnswersOnlyItsOwnNodeAndOnlyFullFrames) {
  Bench b(Bench::make_config(5));
  b.take();
  b.receive(make_frame(0x606, {0x40, 0x00, 0x10, 0, 0, 0, 0, 0}));
  b.receive(make_frame(0x605, {0x40, 0x00, 0x10, 0}));
  EXPECT_TRUE(b.take().empty());
}

}  // namespace
}  // namespace gantry::sim::test
