#include "gantry/canopen/emcy.hpp"

#include <cstdio>

#include "gantry/canopen/cob_id.hpp"

namespace gantry::canopen {

std::optional<EmcyMessage> parse_emcy(const can::Frame& frame, std::int64_t now) {
  if (frame.rtr || function_code(frame.id) != kCobEmcy || node_of(frame.id) == 0)
    return std::nullopt;
  // CiA 301 says 8 bytes; some devices send only code and register, which is still useful.
  if (frame.len < 3) return std::nullopt;
  EmcyMessage m;
  m.node = node_of(frame.id);
  m.error_code = can::get_u16(&frame.data[0]);
  m.error_register = frame.data[2];
  for (std::size_t i = 0; i < 5 && 3 + i < frame.len; ++i) m.manufacturer[i] = frame.data[3 + i];
  m.time_ns = now;
  return m;
}

namespace {

struct CodeText {
  std::uint16_t code;
  const char* text;
};

// Exact codes seen from servo drives (CiA 301 general codes and the CiA 402 drive profile ones).
constexpr CodeText kCodes[] = {
    {0x0000, "no error / error reset"},
    {0x1000, "generic error"},
    {0x2000, "current"},
    {0x2100, "current, device input side"},
    {0x2200, "current inside the device"},
    {0x2211, "internal current no. 1"},
    {0x2214, "over current in the device"},
    {0x2220, "continuous over current (device)"},
    {0x2300, "current, device output side"},
    {0x2310, "continuous over current"},
    {0x2311, "continuous over current no. 1"},
    {0x2320, "short circuit / earth leakage"},
    {0x2330, "earth leakage"},
    {0x2340, "short circuit"},
    {0x3000, "voltage"},
    {0x3100, "mains voltage"},
    {0x3110, "mains over voltage"},
    {0x3120, "mains under voltage"},
    {0x3130, "phase failure"},
    {0x3200, "DC link voltage"},
    {0x3210, "DC link over voltage"},
    {0x3220, "DC link under voltage"},
    {0x3230, "load error"},
    {0x3300, "output voltage"},
    {0x3310, "output over voltage"},
    {0x4000, "temperature"},
    {0x4100, "ambient temperature"},
    {0x4110, "excess ambient temperature"},
    {0x4200, "device temperature"},
    {0x4210, "excess device temperature"},
    {0x4300, "drive temperature"},
    {0x4310, "excess drive temperature"},
    {0x4400, "supply temperature"},
    {0x5000, "device hardware"},
    {0x5100, "supply"},
    {0x5112, "supply low voltage (24 V)"},
    {0x5200, "control"},
    {0x5210, "measurement circuit"},
    {0x5300, "operating unit"},
    {0x5400, "power section"},
    {0x5410, "output stages"},
    {0x5441, "contact 1 (safe torque off)"},
    {0x5500, "data storage"},
    {0x5530, "EEPROM / flash"},
    {0x6000, "device software"},
    {0x6010, "software reset (watchdog)"},
    {0x6100, "internal software"},
    {0x6200, "user software"},
    {0x6300, "data record"},
    {0x6320, "parameter error"},
    {0x7000, "additional modules"},
    {0x7100, "power"},
    {0x7110, "brake chopper"},
    {0x7120, "motor"},
    {0x7121, "motor blocked"},
    {0x7300, "sensor"},
    {0x7303, "resolver 1 fault"},
    {0x7305, "incremental sensor 1 (encoder) fault"},
    {0x7306, "incremental sensor 2 fault"},
    {0x7310, "speed"},
    {0x7320, "position"},
    {0x7500, "communication"},
    {0x7600, "data storage (external)"},
    {0x8000, "monitoring"},
    {0x8100, "communication"},
    {0x8110, "CAN overrun (objects lost)"},
    {0x8120, "CAN in error passive mode"},
    {0x8130, "life guard error or heartbeat error"},
    {0x8140, "recovered from bus-off"},
    {0x8141, "bus-off occurred"},
    {0x8150, "CAN-ID collision"},
    {0x8200, "protocol error"},
    {0x8210, "PDO not processed due to length error"},
    {0x8220, "PDO length exceeded"},
    {0x8240, "unexpected SYNC data length"},
    {0x8250, "RPDO timeout"},
    {0x8300, "torque control"},
    {0x8311, "excess torque"},
    {0x8400, "velocity speed controller"},
    {0x8500, "position controller"},
    {0x8600, "positioning controller"},
    {0x8611, "following error"},
    {0x8612, "reference limit"},
    {0x8700, "sync controller"},
    {0x8800, "winding controller"},
    {0x9000, "external error"},
    {0xF000, "additional functions"},
    {0xF001, "deceleration"},
    {0xF002, "sub-synchronous run"},
    {0xF003, "stroke operation"},
    {0xF004, "control"},
};

}  // namespace

const char* emcy_error_text(std::uint16_t code) {
  for (const auto& c : kCodes) {
    if (c.code == code) return c.text;
  }
  // Not an exact match: the high byte / nibble still tells the family (CiA 301 table 21).
  if (code >= 0xFF00) return "manufacturer specific (device specific)";
  switch (code >> 12) {
    case 0x1:
      return "generic error";
    case 0x2:
      return "current (unlisted code)";
    case 0x3:
      return "voltage (unlisted code)";
    case 0x4:
      return "temperature (unlisted code)";
    case 0x5:
      return "device hardware (unlisted code)";
    case 0x6:
      return "device software (unlisted code)";
    case 0x7:
      return "additional modules (unlisted code)";
    case 0x8:
      return "monitoring (unlisted code)";
    case 0x9:
      return "external error (unlisted code)";
    case 0xF:
      return "additional functions (unlisted code)";
    default:
      return "unknown error code";
  }
}

std::string error_register_text(std::uint8_t reg) {
  static constexpr const char* kBits[8] = {"generic",       "current",
                                           "voltage",       "temperature",
                                           "communication", "device profile specific",
                                           "reserved",      "manufacturer specific"};
  std::string out;
  for (int b = 0; b < 8; ++b) {
    if (reg & (1u << b)) {
      if (!out.empty()) out += ", ";
      out += kBits[b];
    }
  }
  return out.empty() ? "none" : out;
}

std::string describe(const EmcyMessage& m) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "node %u EMCY 0x%04X (%s), register 0x%02X (", m.node,
                m.error_code, emcy_error_text(m.error_code), m.error_register);
  std::string out = buf;
  out += error_register_text(m.error_register);
  std::snprintf(buf, sizeof buf, "), manufacturer %02X %02X %02X %02X %02X", m.manufacturer[0],
                m.manufacturer[1], m.manufacturer[2], m.manufacturer[3], m.manufacturer[4]);
  out += buf;
  return out;
}

bool EmcyConsumer::on_frame(const can::Frame& frame, std::int64_t now, EventSink& events) {
  if (frame.id != kCobEmcy + node_id_) return false;
  auto m = parse_emcy(frame, now);
  if (!m) return false;
  last_ = *m;
  ++count_;
  events.push({m->error_code == 0 ? EventKind::kEmcyCleared : EventKind::kEmcy, node_id_,
               m->error_code, m->error_register, now});
  return true;
}

}  // namespace gantry::canopen
