#pragma once
// A drive's electronic data sheet (CiA 306, the INI form): the objects of its dictionary with
// their names, types, access and PDO mappability, as the vendor describes them. Read here so that
// the master can check, before it touches the bus, that the drive has every object its boot
// sequence writes and maps (eds_check.hpp). Pure: text in, objects or one precise error out.
//
// Read with libinih (Debian's libinih, built with a 200-byte line buffer and no realloc): the
// reader feeds inih one line at a time and refuses a longer line itself, since inih would cut it
// and read the rest as a line of its own. A `;` starts a comment at the start of a line, or after
// whitespace inside one (inih's inline comments); `x;y` stays one value. Keys and section names
// are compared without regard to case, as CiA 306 says.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gantry::canopen::eds {

// CiA 306 AccessType.
enum class Access : std::uint8_t { kRo, kWo, kRw, kRwr, kRww, kConst };
const char* to_string(Access access);
// SDO directions: readable (ro, rw, rwr, rww, const) and writable (rw, wo, rww, rwr).
bool readable(Access access);
bool writable(Access access);

// CiA 301 object codes as CiA 306 gives them in ObjectType.
enum class ObjectType : std::uint8_t {
  kNull = 0x0,
  kDomain = 0x2,
  kDefType = 0x5,
  kDefStruct = 0x6,
  kVar = 0x7,
  kArray = 0x8,
  kRecord = 0x9,
};

// Size in bytes of a CiA 301 basic data type (0x0001 BOOLEAN .. 0x001B UNSIGNED64); 0 for the
// types of variable length (strings, DOMAIN) and unknown ones.
std::uint8_t data_type_size(std::uint16_t data_type);
// "UNSIGNED32", "INTEGER16", ...; "0x00XX" for others.
std::string data_type_name(std::uint16_t data_type);
bool data_type_signed(std::uint16_t data_type);
bool data_type_known(std::uint16_t data_type);
// Whether an integer type (BOOLEAN, INTEGERn, UNSIGNEDn up to 4 bytes) holds `value`; false for
// other types.
bool data_type_holds(std::uint16_t data_type, std::int64_t value);

// A number of DefaultValue / LowLimit / HighLimit: a literal, or "$NODEID+literal" (the node id
// added when the drive applies it).
struct Number {
  std::int64_t value = 0;
  bool plus_node_id = false;
};

// One object ([1018]) or sub-object ([1018sub1]).
struct Object {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  bool is_sub = false;  // a [XXXXsubY] section
  int line = 0;         // of its section header
  std::string parameter_name;
  ObjectType object_type = ObjectType::kVar;
  std::uint16_t data_type = 0;  // 0: none given (ARRAY, RECORD)
  std::optional<Access> access;
  bool pdo_mapping = false;
  std::optional<std::uint8_t> sub_number;  // ARRAY, RECORD: number of sub-objects
  std::string default_text;                // DefaultValue as written (strings keep it)
  std::optional<Number> default_value, low_limit, high_limit;  // numeric types only

  bool is_variable() const { return object_type == ObjectType::kVar; }
};

// Where a list ([MandatoryObjects] ...) puts an object.
enum class ObjectList : std::uint8_t { kMandatory, kOptional, kManufacturer };
const char* to_string(ObjectList list);

struct Eds {
  std::string source;
  std::vector<Object> objects;  // sorted by (index, is_sub, subindex)

  // The object an SDO addresses: the variable itself for a VAR at sub 0, else the sub-object.
  const Object* find(std::uint16_t index, std::uint8_t subindex) const;
  // The object (its [XXXX] section), nullptr if absent.
  const Object* find_object(std::uint16_t index) const;
  // Sub-objects of an ARRAY / RECORD.
  int sub_count(std::uint16_t index) const;
};

// A refusal of a file: where, and why.
struct EdsError {
  std::string file;
  int line = 0;  // 0: the file as a whole
  std::string section;
  std::string key;
  std::string reason;
  // "drive.eds:12: [1018sub1] DataType: ..." (line, section, key omitted when not known).
  std::string message() const;
};

struct ParseResult {
  Eds eds;
  std::optional<EdsError> error;
  bool ok() const { return !error.has_value(); }
};

ParseResult parse(std::string_view text, const std::string& source);

}  // namespace gantry::canopen::eds
