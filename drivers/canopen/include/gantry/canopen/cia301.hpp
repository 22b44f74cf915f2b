#pragma once
// The facts of CiA 301 (the CANopen application layer) that this code relies on, defined once for
// both sides of the bus: the master (drivers/canopen) and the simulated drives (sim/). Object
// indices of the communication profile, the PDO parameter objects, SDO command specifiers and
// abort codes, EMCY error codes and the error register bits. The CiA 402 drive profile's objects
// and bits are in cia402.hpp; the frame identifiers of the predefined connection set in cob_id.hpp.

#include <cstdint>

namespace gantry::canopen {

// Object indices of the communication profile (CiA 301, 7.5).
namespace od {
inline constexpr std::uint16_t kDeviceType = 0x1000;
inline constexpr std::uint16_t kErrorRegister = 0x1001;
inline constexpr std::uint16_t kManufacturerDeviceName = 0x1008;
inline constexpr std::uint16_t kConsumerHeartbeatTime = 0x1016;  // sub n: (node << 16) | ms
inline constexpr std::uint16_t kProducerHeartbeatTime = 0x1017;  // ms
inline constexpr std::uint16_t kIdentity = 0x1018;  // vendor, product, revision, serial
inline constexpr std::uint16_t kSyncCounterOverflow = 0x1019;
// PDO parameter objects: one per PDO, the first at these indices.
inline constexpr std::uint16_t kRpdoCommunication = 0x1400;
inline constexpr std::uint16_t kRpdoMapping = 0x1600;
inline constexpr std::uint16_t kTpdoCommunication = 0x1800;
inline constexpr std::uint16_t kTpdoMapping = 0x1A00;
}  // namespace od

// Communication parameter objects (sub 1 COB-ID, sub 2 transmission type, TPDO sub 3 inhibit time
// in 100 us, sub 5 event timer in ms, sub 6 SYNC start value) and mapping objects of PDO n
// (0-based).
constexpr std::uint16_t rpdo_communication(int n) {
  return static_cast<std::uint16_t>(od::kRpdoCommunication + n);
}
constexpr std::uint16_t rpdo_mapping(int n) {
  return static_cast<std::uint16_t>(od::kRpdoMapping + n);
}
constexpr std::uint16_t tpdo_communication(int n) {
  return static_cast<std::uint16_t>(od::kTpdoCommunication + n);
}
constexpr std::uint16_t tpdo_mapping(int n) {
  return static_cast<std::uint16_t>(od::kTpdoMapping + n);
}

// Bits of a PDO COB-ID entry (sub 1 of a communication parameter object).
inline constexpr std::uint32_t kPdoCobIdInvalid = 0x80000000u;   // bit 31: PDO disabled
inline constexpr std::uint32_t kPdoCobIdExtended = 0x20000000u;  // bit 29: 29-bit identifier
// Bits 0..10: the 11-bit identifier; bits 11..28 must stay clear for an 11-bit COB-ID.
inline constexpr std::uint32_t kPdoCobIdIdentifier = 0x7FF;
inline constexpr std::uint32_t kPdoCobIdReserved = 0x1FFFF800u;
// Transmission types (sub 2): 0 synchronous acyclic, 1..240 every n-th SYNC, 254/255 event-driven.
inline constexpr std::uint8_t kTransmissionSynchronous = 1;  // act/send at every SYNC
inline constexpr std::uint8_t kTransmissionLastSynchronous = 240;
constexpr bool is_synchronous_transmission(std::int64_t type) { return type <= 240; }

// A mapping entry: (index << 16) | (subindex << 8) | length in bits.
constexpr std::uint32_t pdo_mapping_entry(std::uint16_t index, std::uint8_t subindex,
                                          std::uint8_t bits) {
  return (std::uint32_t{index} << 16) | (std::uint32_t{subindex} << 8) | bits;
}

// Byte 0 of an SDO frame (CiA 301, 7.2.4.3): the command specifier in bits 7..5, kept in place
// here so that a request or reply is built by or-ing the flags of its kind into it.
namespace sdo {
inline constexpr std::uint8_t kSpecifierMask = 0xE0;
// Client command specifiers (client -> server).
inline constexpr std::uint8_t kCcsDownloadSegment = 0x00;
inline constexpr std::uint8_t kCcsDownloadInitiate = 0x20;
inline constexpr std::uint8_t kCcsUploadInitiate = 0x40;
inline constexpr std::uint8_t kCcsUploadSegment = 0x60;
// Server command specifiers (server -> client).
inline constexpr std::uint8_t kScsUploadSegment = 0x00;
inline constexpr std::uint8_t kScsDownloadSegment = 0x20;
inline constexpr std::uint8_t kScsUploadInitiate = 0x40;
inline constexpr std::uint8_t kScsDownloadInitiate = 0x60;
// Abort transfer, either way; bytes 1..3 the object, 4..7 the abort code.
inline constexpr std::uint8_t kAbort = 0x80;
// Flags of byte 0.
inline constexpr std::uint8_t kToggle = 0x10;          // segments: alternates from 0
inline constexpr std::uint8_t kExpedited = 0x02;       // initiate: the data is in bytes 4..7
inline constexpr std::uint8_t kSizeIndicated = 0x01;   // initiate: the size is given
inline constexpr std::uint8_t kNoMoreSegments = 0x01;  // segment: the last one
// Bytes of the data field that carry no data: n of an expedited initiate (of 4), of a segment
// (of 7).
constexpr std::uint8_t expedited_unused(std::uint8_t byte0) { return (byte0 >> 2) & 0x03; }
constexpr std::uint8_t segment_unused(std::uint8_t byte0) { return (byte0 >> 1) & 0x07; }
constexpr std::uint8_t expedited_unused_bits(std::uint8_t unused) {
  return static_cast<std::uint8_t>(unused << 2);
}
constexpr std::uint8_t segment_unused_bits(std::uint8_t unused) {
  return static_cast<std::uint8_t>(unused << 1);
}
}  // namespace sdo

// SDO abort codes (CiA 301, table 22); sdo_abort.hpp has their meaning.
namespace sdo_abort {
inline constexpr std::uint32_t kToggleBit = 0x05030000;
inline constexpr std::uint32_t kTimeout = 0x05040000;
inline constexpr std::uint32_t kCommandUnknown = 0x05040001;
inline constexpr std::uint32_t kOutOfMemory = 0x05040005;
inline constexpr std::uint32_t kUnsupportedAccess = 0x06010000;
inline constexpr std::uint32_t kWriteOnly = 0x06010001;
inline constexpr std::uint32_t kReadOnly = 0x06010002;
inline constexpr std::uint32_t kObjectDoesNotExist = 0x06020000;
inline constexpr std::uint32_t kCannotBeMapped = 0x06040041;
inline constexpr std::uint32_t kPdoLengthExceeded = 0x06040042;
inline constexpr std::uint32_t kLengthMismatch = 0x06070010;
inline constexpr std::uint32_t kSubindexDoesNotExist = 0x06090011;
inline constexpr std::uint32_t kValueRange = 0x06090030;
inline constexpr std::uint32_t kGeneralError = 0x08000000;
inline constexpr std::uint32_t kWrongDeviceState = 0x08000022;
}  // namespace sdo_abort

// EMCY error codes a drive of this system raises by itself (CiA 301 table 21; 0x86xx is the
// range CiA 402 gives to motion errors). emcy.hpp names every code it knows for the log.
namespace emcy {
inline constexpr std::uint16_t kNoError = 0x0000;         // error reset
inline constexpr std::uint16_t kHeartbeat = 0x8130;       // life guard / heartbeat error
inline constexpr std::uint16_t kPdoLength = 0x8210;       // PDO not processed: length error
inline constexpr std::uint16_t kFollowingError = 0x8611;  // CiA 402: following error
}  // namespace emcy

// Bits of the error register (object 0x1001, byte 2 of an EMCY frame).
namespace error_register {
inline constexpr std::uint8_t kGeneric = 0x01;
inline constexpr std::uint8_t kCurrent = 0x02;
inline constexpr std::uint8_t kVoltage = 0x04;
inline constexpr std::uint8_t kTemperature = 0x08;
inline constexpr std::uint8_t kCommunication = 0x10;
inline constexpr std::uint8_t kDeviceProfile = 0x20;
inline constexpr std::uint8_t kManufacturer = 0x80;
}  // namespace error_register

}  // namespace gantry::canopen
