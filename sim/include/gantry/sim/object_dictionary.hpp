#pragma once
// The object dictionary of one simulated drive: typed entries with access rights, value ranges and
// PDO mappability, addressed by (index, subindex). Values of numeric entries are kept as int64 so
// that signed and unsigned CANopen types share one representation; the wire encoding is done by
// encode()/decode().

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "gantry/canopen/cia301.hpp"

namespace gantry::sim {

enum class DataType : std::uint8_t { kU8, kI8, kU16, kI16, kU32, kI32, kString };

// Size on the wire in bytes; 0 for kString (its size is the length of its text).
std::size_t size_of(DataType type);

enum class Access : std::uint8_t {
  kConst,     // read only, never changes
  kReadOnly,  // read only, changed by the device (e.g. statusword)
  kReadWrite,
};

// Directions an entry may be mapped into (a bit set).
enum PdoDirection : std::uint8_t { kNoPdo = 0, kRpdo = 1, kTpdo = 2, kAnyPdo = 3 };

struct Entry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  DataType type = DataType::kU32;
  Access access = Access::kReadWrite;
  std::uint8_t pdo = kNoPdo;
  std::int64_t min = 0;  // inclusive value range for writes
  std::int64_t max = 0;
  std::int64_t value = 0;
  std::int64_t default_value = 0;
  std::string text;  // kString only
  const char* name = "";

  std::size_t size() const { return type == DataType::kString ? text.size() : size_of(type); }
  bool writable() const { return access == Access::kReadWrite; }
};

// SDO abort codes: those of CiA 301, by the master's names.
namespace sdo_abort = canopen::sdo_abort;

class ObjectDictionary {
 public:
  // Adds or replaces an entry; default_value is taken from value. Call only while building: it
  // invalidates Entry pointers.
  void add(Entry entry);
  // Convenience for numeric entries.
  void add(std::uint16_t index, std::uint8_t sub, DataType type, Access access, std::int64_t value,
           std::int64_t min, std::int64_t max, std::uint8_t pdo = kNoPdo, const char* name = "");
  void add_string(std::uint16_t index, std::uint8_t sub, std::string text, const char* name = "");

  Entry* find(std::uint16_t index, std::uint8_t sub);
  const Entry* find(std::uint16_t index, std::uint8_t sub) const;
  bool has_index(std::uint16_t index) const;

  // Unchecked access for the device itself (entries must exist).
  std::int64_t get(std::uint16_t index, std::uint8_t sub) const;
  void set(std::uint16_t index, std::uint8_t sub, std::int64_t value);

  // Restores the default value of every entry with first <= index <= last (NMT resets).
  void restore_defaults(std::uint16_t first, std::uint16_t last);

  // Checks of a write from the bus that the dictionary can judge alone: existence, access, size,
  // range. Returns 0 or an SDO abort code. `size` 0 means "not indicated".
  std::uint32_t check_write(std::uint16_t index, std::uint8_t sub, std::size_t size,
                            std::int64_t value) const;
  std::uint32_t check_read(std::uint16_t index, std::uint8_t sub) const;

  const std::vector<Entry>& entries() const { return entries_; }

  // The name of a whole object with sub-entries (an EDS's ParameterName of [1018]); entries keep
  // their own names. Empty if none was given.
  void name_object(std::uint16_t index, std::string name) {
    object_names_[index] = std::move(name);
  }
  std::string object_name(std::uint16_t index) const;

  // Little-endian wire form of a numeric value (low size_of(type) bytes are significant).
  static std::uint32_t encode(DataType type, std::int64_t value);
  // Value of the low size_of(type) bytes of raw, sign-extended for signed types.
  static std::int64_t decode(DataType type, std::uint32_t raw);

 private:
  std::vector<Entry> entries_;  // sorted by (index, sub)
  std::map<std::uint16_t, std::string> object_names_;
};

}  // namespace gantry::sim
