#include "gantry/sim/eds_export.hpp"

#include <cstdio>
#include <limits>
#include <map>
#include <vector>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cob_id.hpp"

namespace gantry::sim {

namespace {

std::uint16_t eds_data_type(DataType t) {
  switch (t) {
    case DataType::kU8:
      return 0x0005;
    case DataType::kI8:
      return 0x0002;
    case DataType::kU16:
      return 0x0006;
    case DataType::kI16:
      return 0x0003;
    case DataType::kU32:
      return 0x0007;
    case DataType::kI32:
      return 0x0004;
    case DataType::kString:
      return 0x0009;
  }
  return 0;
}

bool is_signed(DataType t) {
  return t == DataType::kI8 || t == DataType::kI16 || t == DataType::kI32;
}

// CiA 306 AccessType. A read-write entry that only one PDO direction may carry says which.
const char* access_type(const Entry& e) {
  switch (e.access) {
    case Access::kConst:
      return "const";
    case Access::kReadOnly:
      return "ro";
    case Access::kReadWrite:
      if (e.pdo == kRpdo) return "rww";
      if (e.pdo == kTpdo) return "rwr";
      return "rw";
  }
  return "rw";
}

std::string hex(std::int64_t v, int digits) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%0*llX", digits, static_cast<unsigned long long>(v));
  return b;
}

std::string number(const Entry& e, std::int64_t v) {
  if (is_signed(e.type)) return std::to_string(v);
  return hex(v, static_cast<int>(2 * size_of(e.type)));
}

bool is_pdo_cob_id(const Entry& e) {
  // The communication objects of all 512 RPDOs and TPDOs run up to their mapping objects.
  namespace od = canopen::od;
  return e.sub == 1 && ((e.index >= od::kRpdoCommunication && e.index < od::kRpdoMapping) ||
                        (e.index >= od::kTpdoCommunication && e.index < od::kTpdoMapping));
}

void variable(std::string& out, const Entry& e, const std::string& name, std::uint8_t node) {
  out += "ParameterName=" + name + "\n";
  out += "ObjectType=0x7\n";
  out += "DataType=" + hex(eds_data_type(e.type), 4) + "\n";
  out += std::string("AccessType=") + access_type(e) + "\n";
  if (e.type == DataType::kString) {
    out += "DefaultValue=" + e.text + "\n";
  } else if (is_pdo_cob_id(e) &&
             canopen::node_of(static_cast<std::uint32_t>(e.default_value)) == node) {
    out += "DefaultValue=$NODEID+" + hex(e.default_value - node, 0) + "\n";
  } else {
    out += "DefaultValue=" + number(e, e.default_value) + "\n";
  }
  if (e.type != DataType::kString) {
    // Limits narrower than the type's own range only.
    const int bits = static_cast<int>(8 * size_of(e.type));
    const std::int64_t lo = is_signed(e.type) ? -(std::int64_t{1} << (bits - 1)) : 0;
    const std::int64_t hi =
        is_signed(e.type) ? (std::int64_t{1} << (bits - 1)) - 1 : (std::int64_t{1} << bits) - 1;
    if (e.min != lo || e.max != hi) {
      out += "LowLimit=" + number(e, e.min) + "\n";
      out += "HighLimit=" + number(e, e.max) + "\n";
    }
  }
  out += std::string("PDOMapping=") + (e.pdo != kNoPdo ? "1" : "0") + "\n";
}

}  // namespace

std::string export_eds(const Drive& drive, const DriveConfig& config) {
  const ObjectDictionary& od = drive.dictionary();
  std::map<std::uint16_t, std::vector<const Entry*>> objects;
  for (const Entry& e : od.entries()) objects[e.index].push_back(&e);

  std::string out;
  out += "; The object dictionary of one gantry-sim drive, as an EDS (CiA 306).\n";
  out += "; Written by `gantry-sim --export-eds FILE`: do not edit, regenerate it.\n\n";
  out += "[FileInfo]\nFileName=gantry-sim.eds\nFileVersion=1\nFileRevision=0\nEDSVersion=4.0\n";
  out += "Description=Simulated CiA 402 drive (cyclic synchronous position)\n";
  out += "CreatedBy=gantry-sim\n\n";
  out += "[DeviceInfo]\nVendorName=gantry-sim (simulator, no vendor id)\n";
  out += "VendorNumber=" + hex(config.vendor_id, 8) + "\n";
  out += "ProductName=" + config.device_name + "\n";
  out += "ProductNumber=" + hex(config.product_code, 8) + "\n";
  out += "RevisionNumber=" + hex(config.revision, 8) + "\n";
  out += "BaudRate_10=1\nBaudRate_20=1\nBaudRate_50=1\nBaudRate_125=1\nBaudRate_250=1\n";
  out += "BaudRate_500=1\nBaudRate_800=1\nBaudRate_1000=1\n";
  out += "SimpleBootUpMaster=0\nSimpleBootUpSlave=1\nGranularity=8\nDynamicChannelsSupported=0\n";
  out += "GroupMessaging=0\nNrOfRXPDO=4\nNrOfTXPDO=4\nLSS_Supported=0\n\n";
  out += "[DummyUsage]\nDummy0001=0\nDummy0002=0\nDummy0003=0\nDummy0004=0\nDummy0005=0\n";
  out += "Dummy0006=0\nDummy0007=0\n\n";

  std::vector<std::uint16_t> lists[3];  // mandatory, optional, manufacturer
  for (const auto& [index, entries] : objects) {
    if (index == 0x1000 || index == 0x1001 || index == 0x1018) {
      lists[0].push_back(index);
    } else if (index >= 0x2000 && index <= 0x5FFF) {
      lists[2].push_back(index);
    } else {
      lists[1].push_back(index);
    }
  }
  const char* list_names[3] = {"MandatoryObjects", "OptionalObjects", "ManufacturerObjects"};
  for (int l = 0; l < 3; ++l) {
    out += std::string("[") + list_names[l] + "]\n";
    out += "SupportedObjects=" + std::to_string(lists[l].size()) + "\n";
    for (std::size_t i = 0; i < lists[l].size(); ++i) {
      out += std::to_string(i + 1) + "=" + hex(lists[l][i], 4) + "\n";
    }
    out += "\n";
  }

  for (const auto& [index, entries] : objects) {
    char section[16];
    std::snprintf(section, sizeof section, "%04X", index);
    const bool single = entries.size() == 1 && entries[0]->sub == 0;
    if (single) {
      out += std::string("[") + section + "]\n";
      variable(out, *entries[0], entries[0]->name, config.node_id);
      out += "\n";
      continue;
    }
    // An ARRAY when every entry past sub 0 has one type, else a RECORD (CiA 301).
    bool array = true;
    for (const Entry* e : entries) {
      if (e->sub > 0 && e->type != entries.back()->type) array = false;
    }
    std::string name = od.object_name(index);
    if (name.empty()) name = entries.back()->name;
    out += std::string("[") + section + "]\n";
    out += "ParameterName=" + name + "\n";
    out += std::string("ObjectType=") + (array ? "0x8" : "0x9") + "\n";
    out += "SubNumber=" + std::to_string(entries.size()) + "\n\n";
    for (const Entry* e : entries) {
      char sub[24];
      std::snprintf(sub, sizeof sub, "%04Xsub%X", index, e->sub);
      out += std::string("[") + sub + "]\n";
      variable(out, *e, e->name, config.node_id);
      out += "\n";
    }
  }
  return out;
}

}  // namespace gantry::sim
