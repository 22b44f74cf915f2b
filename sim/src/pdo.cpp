#include "gantry/sim/pdo.hpp"

#include <algorithm>
#include <string>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/cob_id.hpp"

namespace gantry::sim {

namespace {

namespace od = canopen::od;
namespace sdo_abort = canopen::sdo_abort;
using canopen::kPdoCobIdExtended;
using canopen::kPdoCobIdIdentifier;
using canopen::kPdoCobIdInvalid;
using canopen::kPdoCobIdReserved;

constexpr std::int64_t kMsNs = 1'000'000;
constexpr std::int64_t kU32Max = 0xFFFFFFFFll;

constexpr std::uint16_t kRpdoComm = od::kRpdoCommunication;
constexpr std::uint16_t kRpdoMap = od::kRpdoMapping;
constexpr std::uint16_t kTpdoComm = od::kTpdoCommunication;
constexpr std::uint16_t kTpdoMap = od::kTpdoMapping;

// A mapping entry: index << 16 | subindex << 8 | length in bits.
constexpr std::uint16_t mapped_index(std::uint32_t m) {
  return static_cast<std::uint16_t>(m >> 16);
}
constexpr std::uint8_t mapped_sub(std::uint32_t m) { return static_cast<std::uint8_t>(m >> 8); }
constexpr std::size_t mapped_bits(std::uint32_t m) { return m & 0xFF; }

bool in_block(std::uint16_t index, std::uint16_t first) {
  return index >= first && index < first + Pdo::kCount;
}

bool is_sync_type(std::int64_t type) { return canopen::is_synchronous_transmission(type); }

}  // namespace

void Pdo::add_objects(ObjectDictionary& dict, std::uint8_t node_id) {
  using DT = DataType;
  using A = Access;
  const std::uint32_t id = node_id;
  for (std::uint16_t n = 0; n < kCount; ++n) {
    const std::int64_t rcob = (n == 0 ? 0 : kPdoCobIdInvalid) | (canopen::kCobRpdo[n] + id);
    const std::int64_t tcob = (n == 0 ? 0 : kPdoCobIdInvalid) | (canopen::kCobTpdo[n] + id);
    const std::int64_t every_sync = canopen::kTransmissionSynchronous;
    const std::int64_t last_sync = canopen::kTransmissionLastSynchronous;
    dict.add(kRpdoComm + n, 0, DT::kU8, A::kConst, 2, 0, 0xFF, kNoPdo, "RPDO comm: entries");
    dict.add(kRpdoComm + n, 1, DT::kU32, A::kReadWrite, rcob, 0, kU32Max, kNoPdo, "RPDO COB-ID");
    dict.add(kRpdoComm + n, 2, DT::kU8, A::kReadWrite, every_sync, 0, 0xFF, kNoPdo,
             "RPDO transmission");
    dict.add(kTpdoComm + n, 0, DT::kU8, A::kConst, 6, 0, 0xFF, kNoPdo, "TPDO comm: entries");
    dict.add(kTpdoComm + n, 1, DT::kU32, A::kReadWrite, tcob, 0, kU32Max, kNoPdo, "TPDO COB-ID");
    dict.add(kTpdoComm + n, 2, DT::kU8, A::kReadWrite, every_sync, 0, 0xFF, kNoPdo,
             "TPDO transmission");
    dict.add(kTpdoComm + n, 3, DT::kU16, A::kReadWrite, 0, 0, 0xFFFF, kNoPdo, "TPDO inhibit time");
    dict.add(kTpdoComm + n, 5, DT::kU16, A::kReadWrite, 0, 0, 0xFFFF, kNoPdo, "TPDO event timer");
    dict.add(kTpdoComm + n, 6, DT::kU8, A::kReadWrite, 0, 0, last_sync, kNoPdo, "TPDO SYNC start");
    dict.add(kRpdoMap + n, 0, DT::kU8, A::kReadWrite, n == 0 ? 2 : 0, 0, 8, kNoPdo, "RPDO map: n");
    dict.add(kTpdoMap + n, 0, DT::kU8, A::kReadWrite, n == 0 ? 2 : 0, 0, 8, kNoPdo, "TPDO map: n");
    for (std::uint8_t s = 1; s <= 8; ++s) {
      std::int64_t rmap = 0, tmap = 0;
      if (n == 0 && s == 1) {
        rmap = canopen::pdo_mapping_entry(od::kControlword, 0, 16);
        tmap = canopen::pdo_mapping_entry(od::kStatusword, 0, 16);
      } else if (n == 0 && s == 2) {
        rmap = canopen::pdo_mapping_entry(od::kTargetPosition, 0, 32);
        tmap = canopen::pdo_mapping_entry(od::kPositionActual, 0, 32);
      }
      dict.add(kRpdoMap + n, s, DT::kU32, A::kReadWrite, rmap, 0, kU32Max, kNoPdo, "RPDO map");
      dict.add(kTpdoMap + n, s, DT::kU32, A::kReadWrite, tmap, 0, kU32Max, kNoPdo, "TPDO map");
    }
    // Names of the objects, for the EDS (sim/eds_export.hpp).
    const std::string pdo = std::to_string(n + 1);
    dict.name_object(kRpdoComm + n, "RPDO" + pdo + " communication parameter");
    dict.name_object(kRpdoMap + n, "RPDO" + pdo + " mapping parameter");
    dict.name_object(kTpdoComm + n, "TPDO" + pdo + " communication parameter");
    dict.name_object(kTpdoMap + n, "TPDO" + pdo + " mapping parameter");
  }
}

bool Pdo::is_pdo_object(std::uint16_t index) {
  return in_block(index, kRpdoComm) || in_block(index, kRpdoMap) || in_block(index, kTpdoComm) ||
         in_block(index, kTpdoMap);
}

void Pdo::restart_tpdo(int n) {
  tpdo_sync_counter_[n] = 0;
  tpdo_sent_once_[n] = false;
  tpdo_started_[n] = false;
}

void Pdo::restart_tpdos() {
  for (int n = 0; n < kCount; ++n) restart_tpdo(n);
}

void Pdo::reset() {
  rpdo_ = {};
  restart_tpdos();
}

bool Pdo::enabled(std::uint16_t comm_index) const {
  return (od_.get(comm_index, 1) & kPdoCobIdInvalid) == 0;
}

bool Pdo::any_event_tpdo() const {
  for (int n = 0; n < kCount; ++n) {
    const std::uint16_t comm = static_cast<std::uint16_t>(kTpdoComm + n);
    if (enabled(comm) && !is_sync_type(od_.get(comm, 2))) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Writes of the PDO objects

std::uint32_t Pdo::validate_mapping_entry(std::uint16_t map_index, std::int64_t value) const {
  if (value == 0) return 0;
  const std::uint32_t m = static_cast<std::uint32_t>(value);
  const Entry* e = od_.find(mapped_index(m), mapped_sub(m));
  if (e == nullptr || e->type == DataType::kString) return sdo_abort::kCannotBeMapped;
  const std::uint8_t dir = map_index >= kTpdoMap ? kTpdo : kRpdo;
  if ((e->pdo & dir) == 0) return sdo_abort::kCannotBeMapped;
  if (mapped_bits(m) != e->size() * 8) return sdo_abort::kCannotBeMapped;
  return 0;
}

std::uint32_t Pdo::validate_write(const Entry& entry, std::int64_t value, bool operational) const {
  const std::uint16_t index = entry.index;
  const bool comm = in_block(index, kRpdoComm) || in_block(index, kTpdoComm);
  const bool map = in_block(index, kRpdoMap) || in_block(index, kTpdoMap);
  if (comm && entry.sub == 1) {
    const std::uint32_t v = static_cast<std::uint32_t>(value);
    if ((v & kPdoCobIdExtended) || (v & kPdoCobIdReserved) || (v & kPdoCobIdIdentifier) == 0)
      return sdo_abort::kValueRange;
    const std::uint32_t cur = static_cast<std::uint32_t>(entry.value);
    // The COB-ID of an existing (valid) PDO may not change; disable it first (CiA 301).
    if (!(cur & kPdoCobIdInvalid) && !(v & kPdoCobIdInvalid) &&
        (cur & kPdoCobIdIdentifier) != (v & kPdoCobIdIdentifier)) {
      return sdo_abort::kValueRange;
    }
    return 0;
  }
  if (in_block(index, kTpdoComm) && entry.sub == 3 && enabled(index)) {
    return sdo_abort::kValueRange;  // the inhibit time of a valid PDO is fixed (CiA 301)
  }
  if (comm && entry.sub == 2) {
    // Synchronous (0..240) or event-driven (254, 255); 241..253 are reserved.
    return (is_sync_type(value) || value >= 254) ? 0 : sdo_abort::kValueRange;
  }
  if (map) {
    const std::uint16_t comm_index = static_cast<std::uint16_t>(index - (kRpdoMap - kRpdoComm));
    if (operational || enabled(comm_index)) return sdo_abort::kWrongDeviceState;
    if (entry.sub == 0) {
      std::int64_t bits = 0;
      for (std::uint8_t i = 1; i <= value; ++i) {
        const std::int64_t m = od_.get(index, i);
        if (m == 0 || validate_mapping_entry(index, m) != 0) return sdo_abort::kCannotBeMapped;
        bits += static_cast<std::int64_t>(mapped_bits(static_cast<std::uint32_t>(m)));
      }
      return bits > 64 ? sdo_abort::kPdoLengthExceeded : 0;
    }
    // Entries change only while the mapping is deactivated (sub 0 = 0).
    if (od_.get(index, 0) != 0) return sdo_abort::kWrongDeviceState;
    return validate_mapping_entry(index, value);
  }
  return 0;
}

void Pdo::stored(const Entry& entry) {
  if (in_block(entry.index, kTpdoComm)) restart_tpdo(entry.index - kTpdoComm);
}

// ---------------------------------------------------------------------------------------------
// RPDOs

Pdo::Received Pdo::receive(const can::Frame& frame, bool operational) {
  for (int n = 0; n < kCount; ++n) {
    const std::uint16_t comm = static_cast<std::uint16_t>(kRpdoComm + n);
    if (!enabled(comm) || (od_.get(comm, 1) & kPdoCobIdIdentifier) != frame.id) continue;
    if (!operational) return Received::kIgnored;
    std::size_t bits = 0;
    const std::int64_t count = od_.get(kRpdoMap + n, 0);
    for (std::uint8_t i = 1; i <= count; ++i) {
      bits += mapped_bits(static_cast<std::uint32_t>(od_.get(kRpdoMap + n, i)));
    }
    if (frame.len * 8u < bits) return Received::kTooShort;  // not processed (CiA 301)
    rpdo_[n].pending = true;
    rpdo_[n].data = frame.data;
    return Received::kBuffered;
  }
  return Received::kNotPdo;
}

void Pdo::apply_received(bool at_sync, SdoServer::WriteTarget& device, std::int64_t now_ns,
                         can::FrameSink& out) {
  for (int n = 0; n < kCount; ++n) {
    if (!rpdo_[n].pending) continue;
    if (!at_sync && is_sync_type(od_.get(kRpdoComm + n, 2))) continue;  // waits for its SYNC
    rpdo_[n].pending = false;
    apply_rpdo(n, device, now_ns, out);
  }
}

void Pdo::apply_rpdo(int n, SdoServer::WriteTarget& device, std::int64_t now_ns,
                     can::FrameSink& out) {
  const std::array<std::uint8_t, 8> data = rpdo_[n].data;
  const std::uint16_t map = static_cast<std::uint16_t>(kRpdoMap + n);
  const std::int64_t count = od_.get(map, 0);
  std::size_t byte = 0;
  for (std::uint8_t i = 1; i <= count; ++i) {
    const std::uint32_t m = static_cast<std::uint32_t>(od_.get(map, i));
    const std::size_t bytes = mapped_bits(m) / 8;
    std::uint32_t raw = 0;
    for (std::size_t b = 0; b < bytes && byte + b < 8; ++b) {
      raw |= static_cast<std::uint32_t>(data[byte + b]) << (8 * b);
    }
    byte += bytes;
    Entry* e = od_.find(mapped_index(m), mapped_sub(m));
    if (e == nullptr) continue;
    const std::int64_t value = ObjectDictionary::decode(e->type, raw);
    // A value a SDO write would refuse is dropped here too (e.g. an unsupported mode).
    if (value < e->min || value > e->max || device.validate_write(*e, value) != 0) continue;
    device.store(*e, value, now_ns, out);
  }
}

// ---------------------------------------------------------------------------------------------
// TPDOs

can::Frame Pdo::build_tpdo(int n) const {
  const std::uint16_t comm = static_cast<std::uint16_t>(kTpdoComm + n);
  const std::uint16_t map = static_cast<std::uint16_t>(kTpdoMap + n);
  can::Frame f;
  f.id = static_cast<std::uint32_t>(od_.get(comm, 1) & kPdoCobIdIdentifier);
  const std::int64_t count = od_.get(map, 0);
  std::size_t byte = 0;
  for (std::uint8_t i = 1; i <= count; ++i) {
    const std::uint32_t m = static_cast<std::uint32_t>(od_.get(map, i));
    const std::size_t bytes = mapped_bits(m) / 8;
    const Entry* e = od_.find(mapped_index(m), mapped_sub(m));
    const std::uint32_t raw = e ? ObjectDictionary::encode(e->type, e->value) : 0;
    for (std::size_t b = 0; b < bytes && byte + b < 8; ++b) {
      f.data[byte + b] = static_cast<std::uint8_t>(raw >> (8 * b));
    }
    byte += bytes;
  }
  f.len = static_cast<std::uint8_t>(byte);
  return f;
}

void Pdo::transmit(int n, const can::Frame& f, std::int64_t now_ns, can::FrameSink& out) {
  tpdo_last_[n] = f.data;
  tpdo_sent_once_[n] = true;
  tpdo_last_sent_ns_[n] = now_ns;
  out.push(f);
}

void Pdo::transmit_sync(int sync_counter, std::int64_t now_ns, can::FrameSink& out) {
  const bool counter_on = od_.get(od::kSyncCounterOverflow, 0) != 0 && sync_counter > 0;
  for (int n = 0; n < kCount; ++n) {
    const std::uint16_t comm = static_cast<std::uint16_t>(kTpdoComm + n);
    if (!enabled(comm)) continue;
    const std::int64_t type = od_.get(comm, 2);
    if (!is_sync_type(type)) continue;  // event-driven: see transmit_events()
    if (!tpdo_started_[n]) {
      // SYNC start value (sub 6): with a SYNC counter, counting starts at that SYNC.
      const std::int64_t start = od_.get(comm, 6);
      if (counter_on && start != 0 && sync_counter != start) continue;
      tpdo_started_[n] = true;
    }
    const can::Frame f = build_tpdo(n);
    bool due = false;
    if (type == 0) {
      // Synchronous acyclic: at a SYNC, but only when the mapped data changed.
      due = !tpdo_sent_once_[n] || f.data != tpdo_last_[n];
    } else {
      due = ++tpdo_sync_counter_[n] >= type;
      if (due) tpdo_sync_counter_[n] = 0;
    }
    if (due) transmit(n, f, now_ns, out);
  }
}

void Pdo::transmit_events(std::int64_t t_ns, can::FrameSink& out) {
  for (int n = 0; n < kCount; ++n) {
    const std::uint16_t comm = static_cast<std::uint16_t>(kTpdoComm + n);
    if (!enabled(comm) || is_sync_type(od_.get(comm, 2))) continue;
    const std::int64_t since = t_ns - tpdo_last_sent_ns_[n];
    // The drive looks for changes once per millisecond (its internal cycle) and never sends
    // faster than the inhibit time (sub 3, 100 us units).
    const std::int64_t min_gap = std::max<std::int64_t>(kMsNs, od_.get(comm, 3) * 100'000);
    const std::int64_t timer = od_.get(comm, 5) * kMsNs;
    if (tpdo_sent_once_[n] && since < min_gap) continue;
    const can::Frame f = build_tpdo(n);
    const bool changed = !tpdo_sent_once_[n] || f.data != tpdo_last_[n];
    if (changed || (timer > 0 && since >= timer)) transmit(n, f, t_ns, out);
  }
}

}  // namespace gantry::sim
