// The boot-against-EDS check (drivers/canopen/include/gantry/canopen/eds_check.hpp) on the EDS that
// gantry-sim writes (examples/gantry-sim.eds, made by `gantry-sim --export-eds`): the shipped file
// is current, the boot of this master passes it, and edited copies are refused with the object and
// the reason.
#include "gantry/canopen/eds_check.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "gantry/canopen/eds.hpp"
#include "gantry/sim/eds_export.hpp"

namespace gantry::canopen {
namespace {

std::string shipped() {
  std::ifstream f(GANTRY_EXAMPLES_DIR "/gantry-sim.eds");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

DriveSetup setup_for(std::uint8_t node) {
  DriveSetup s;
  s.node_id = node;
  s.following_error_timeout_ms = 50;  // every optional write of the boot
  return s;
}

// `text` with `key` of [section] set to `value` (the key must exist).
std::string set_key(std::string text, const std::string& section, const std::string& key,
                    const std::string& value) {
  const std::size_t at = text.find("\n[" + section + "]\n");
  EXPECT_NE(at, std::string::npos) << section;
  const std::size_t k = text.find("\n" + key + "=", at + 1);
  const std::size_t next = text.find("\n[", at + 1);
  EXPECT_TRUE(k != std::string::npos && k < next) << section << " " << key;
  const std::size_t end = text.find('\n', k + 1);
  text.replace(k + 1, end - k - 1, key + "=" + value);
  return text;
}

// `text` without the section [name] (up to the next section).
std::string drop_section(std::string text, const std::string& name) {
  const std::size_t at = text.find("\n[" + name + "]\n");
  EXPECT_NE(at, std::string::npos) << name;
  const std::size_t next = text.find("\n[", at + 1);
  text.erase(at, next - at);
  return text;
}

// `text` without object `index` ("60C2"): its sections and its line in [OptionalObjects].
std::string drop_object(std::string text, const std::string& index) {
  for (int sub = 255; sub >= 0; --sub) {
    char name[16];
    std::snprintf(name, sizeof name, "%ssub%X", index.c_str(), sub);
    if (text.find("\n[" + std::string(name) + "]\n") != std::string::npos) {
      text = drop_section(text, name);
    }
  }
  text = drop_section(text, index);
  // Renumber the list: the entries after it move up by one.
  const std::size_t list = text.find("\n[OptionalObjects]\n");
  const std::size_t list_end = text.find("\n\n", list + 1);
  std::istringstream in(text.substr(list + 1, list_end - list - 1));
  std::string line, rebuilt;
  int count = 0;
  std::vector<std::string> indices;
  while (std::getline(in, line)) {
    if (line.rfind("SupportedObjects=", 0) == 0 || line[0] == '[') continue;
    const std::string value = line.substr(line.find('=') + 1);
    if (value != "0x" + index) indices.push_back(value);
  }
  rebuilt = "[OptionalObjects]\nSupportedObjects=" + std::to_string(indices.size()) + "\n";
  for (const auto& v : indices) rebuilt += std::to_string(++count) + "=" + v + "\n";
  rebuilt.pop_back();
  text.replace(list + 1, list_end - list - 1, rebuilt);
  return text;
}

std::vector<std::string> check(const std::string& text, const DriveSetup& setup) {
  const eds::ParseResult r = eds::parse(text, "edited.eds");
  EXPECT_TRUE(r.ok()) << r.error->message();
  return check_boot_against_eds(r.eds, setup);
}

TEST(EdsCheck, TheShippedSimulatorEdsIsCurrent) {
  // Regenerate: build/sim/gantry-sim --export-eds examples/gantry-sim.eds
  const sim::DriveConfig config;
  const sim::Drive drive(config);
  EXPECT_EQ(shipped(), sim::export_eds(drive, config))
      << "examples/gantry-sim.eds is stale: regenerate it with gantry-sim --export-eds";
}

TEST(EdsCheck, TheSimulatorAcceptsTheBoot) {
  const std::string text = shipped();
  ASSERT_FALSE(text.empty());
  for (std::uint8_t node : {1, 2, 3, 127}) {
    EXPECT_EQ(check(text, setup_for(node)), std::vector<std::string>{}) << int(node);
  }
  DriveSetup with_vendor = setup_for(2);
  with_vendor.vendor_writes = {{0x2000, 1, 7, 1}, {0x2000, 2, 2500, 4}, {0x2000, 3, 0xFFF6, 2}};
  EXPECT_EQ(check(text, with_vendor), std::vector<std::string>{});
}

TEST(EdsCheck, ReadOnlyTargetPosition) {
  const auto r = check(set_key(shipped(), "607A", "AccessType", "ro"), setup_for(2));
  EXPECT_EQ(r, std::vector<std::string>{
                   "node 2: 0x607A:00 'target position' is ro in the EDS, the boot maps it into "
                   "RPDO1 (needs rw, wo or rww)"});
}

TEST(EdsCheck, MissingInterpolationPeriod) {
  const auto r = check(drop_object(shipped(), "60C2"), setup_for(3));
  EXPECT_EQ(r, std::vector<std::string>{
                   "node 3: 0x60C2 is missing from the EDS (a CSP drive of this master needs it)"});
}

TEST(EdsCheck, MappingWithOneEntry) {
  // By the sub-index's limit...
  auto r = check(set_key(shipped(), "1600sub0", "HighLimit", "0x01"), setup_for(1));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0],
            "node 1: 0x1600 'RPDO1 mapping parameter' sub 0 allows at most 1 entries (HighLimit), "
            "the boot maps 2 into RPDO1");
  // ... and by the sub-objects the object has.
  std::string one = shipped();
  for (int s = 2; s <= 8; ++s) one = drop_section(one, "1A00sub" + std::to_string(s));
  one = set_key(one, "1A00", "SubNumber", "2");
  r = check(one, setup_for(1));
  EXPECT_EQ(r, (std::vector<std::string>{
                   "node 1: 0x1A00:02 is missing from the EDS: 'TPDO1 mapping parameter' has no "
                   "such sub-object (boot step 'TPDO1 map position actual' writes it)",
                   "node 1: 0x1A00 'TPDO1 mapping parameter' has 1 mapping entries in the EDS "
                   "(SubNumber 2), the boot maps 2 into TPDO1"}));
}

TEST(EdsCheck, NonMappableObject) {
  const auto r = check(set_key(shipped(), "6041", "PDOMapping", "0"), setup_for(2));
  EXPECT_EQ(r, std::vector<std::string>{
                   "node 2: 0x6041:00 'statusword' is not PDO-mappable in the EDS (PDOMapping=0), "
                   "the boot maps it into TPDO1"});
}

TEST(EdsCheck, MappedLengthAndDirection) {
  const auto r = check(set_key(shipped(), "6064", "DataType", "0x0003"), setup_for(2));
  EXPECT_EQ(r, std::vector<std::string>{
                   "node 2: 0x6064:00 'position actual' is INTEGER16 (16 bits) in the EDS, the "
                   "boot maps 32 bits of it into TPDO1"});
  const auto wo = check(set_key(shipped(), "6041", "AccessType", "wo"), setup_for(2));
  EXPECT_EQ(wo, std::vector<std::string>{
                    "node 2: 0x6041:00 'statusword' is wo in the EDS, the boot maps it into TPDO1 "
                    "(needs ro, rw, rwr or const)"});
}

TEST(EdsCheck, WritesNeedWritableObjectsOfTheirSize) {
  auto r = check(set_key(shipped(), "1017", "AccessType", "ro"), setup_for(2));
  EXPECT_EQ(r, std::vector<std::string>{
                   "node 2: 0x1017:00 'producer heartbeat time' is ro in the EDS, boot step "
                   "'producer heartbeat' writes it (needs rw, wo, rww or rwr)"});
  r = check(set_key(shipped(), "6007", "HighLimit", "2"), setup_for(2));
  EXPECT_EQ(r, std::vector<std::string>{
                   "node 2: 0x6007:00 'abort connection option code': boot step 'abort connection "
                   "option' writes 3, outside the EDS's LowLimit..HighLimit (0..2)"});
}

TEST(EdsCheck, VendorWriteOfTheWrongDataType) {
  DriveSetup s = setup_for(2);
  s.vendor_writes = {{0x2000, 1, 5, 2}, {0x2000, 2, 30000, 4}, {0x2001, 0, 1, 1}};
  const auto r = check(shipped(), s);
  EXPECT_EQ(r, (std::vector<std::string>{
                   "node 2: 0x2000:01 'motor pole pairs' is UNSIGNED8 (1 bytes) in the EDS, boot "
                   "step 'vendor write 0x2000:01' writes 2 bytes",
                   "node 2: 0x2000:02 'motor current limit (mA)': boot step 'vendor write "
                   "0x2000:02' writes 30000, outside the EDS's LowLimit..HighLimit (0..20000)",
                   "node 2: 0x2001 is missing from the EDS (boot step 'vendor write 0x2001:00' "
                   "writes it)"}));
  const eds::ParseResult e = eds::parse(shipped(), "gantry-sim.eds");
  EXPECT_EQ(eds_object_size(e.eds, 0x2000, 1), 1);
  EXPECT_EQ(eds_object_size(e.eds, 0x2000, 2), 4);
  EXPECT_EQ(eds_object_size(e.eds, 0x2000, 9), 0);
}

}  // namespace
}  // namespace gantry::canopen
