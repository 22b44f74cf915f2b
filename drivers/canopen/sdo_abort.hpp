#pragma once
// SDO abort codes (CiA 301 table 22) and their meaning.

#include <cstdint>

namespace gantry::canopen {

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

// Meaning of an abort code; "unknown SDO abort code" for codes outside the table.
const char* sdo_abort_text(std::uint32_t code);

}  // namespace gantry::canopen
