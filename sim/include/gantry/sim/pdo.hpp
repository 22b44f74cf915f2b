#pragma once
// The PDOs of one simulated drive (CiA 301): the communication and mapping objects
// (0x1400/0x1600 RPDO, 0x1800/0x1A00 TPDO), the rules for writing them, RPDO reception and
// TPDO transmission (synchronous, every n-th SYNC, acyclic, event-driven with inhibit time and
// event timer), the counterpart of the master's pdo (drivers/canopen). Pure like the drive:
// frames and a time value in, frames out; what a received value does is the device's
// (SdoServer::WriteTarget, the same rules as for a SDO write).

#include <array>
#include <cstdint>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/sim/object_dictionary.hpp"
#include "gantry/sim/sdo_server.hpp"

namespace gantry::sim {

class Pdo {
 public:
  static constexpr int kCount = 4;  // RPDOs and TPDOs each

  // Reads and writes the PDO objects of `od`, which must outlive it.
  explicit Pdo(ObjectDictionary& od) : od_(od) {}

  // Adds the PDO objects to a dictionary being built. Defaults: RPDO1 = controlword + target
  // position, TPDO1 = statusword + position actual, both every SYNC; the others disabled and
  // empty (a master maps what it needs).
  static void add_objects(ObjectDictionary& od, std::uint8_t node_id);
  static bool is_pdo_object(std::uint16_t index);

  // Boot: no RPDO waits for its SYNC, and every TPDO starts afresh (as after restart_tpdos()).
  void reset();
  // NMT start: SYNC counters, SYNC start values and "changed" comparisons start afresh.
  void restart_tpdos();

  // The rules of CiA 301 for a write of a PDO object (COB-ID, transmission type, inhibit time,
  // mapping): 0 or an abort code; 0 for any other object. `operational`: the NMT state.
  std::uint32_t validate_write(const Entry& entry, std::int64_t value, bool operational) const;
  // After a stored write: a TPDO whose communication changed starts afresh.
  void stored(const Entry& entry);

  enum class Received {
    kNotPdo,    // no enabled RPDO has this COB-ID
    kIgnored,   // an RPDO, but not operational
    kTooShort,  // shorter than its mapping: not processed (the device reports it, EMCY 0x8210)
    kBuffered,  // kept until apply_received()
  };
  Received receive(const can::Frame& frame, bool operational);

  // Writes the buffered RPDOs into the dictionary through `device`: at a SYNC all of them, on
  // arrival (`at_sync` false) only the event-driven ones. A value the device would refuse from a
  // SDO write is dropped.
  void apply_received(bool at_sync, SdoServer::WriteTarget& device, std::int64_t now_ns,
                      can::FrameSink& out);

  // At a SYNC (with its counter, 0 if none): the synchronous TPDOs due.
  void transmit_sync(int sync_counter, std::int64_t now_ns, can::FrameSink& out);
  // The event-driven TPDOs at t_ns: on change (looked at once per ms, no faster than the inhibit
  // time) and on their event timer.
  void transmit_events(std::int64_t t_ns, can::FrameSink& out);

  bool any_event_tpdo() const;  // an enabled TPDO is event-driven
  bool enabled(std::uint16_t comm_index) const;

 private:
  struct RpdoBuffer {
    bool pending = false;
    std::array<std::uint8_t, 8> data{};
  };

  std::uint32_t validate_mapping_entry(std::uint16_t map_index, std::int64_t value) const;
  void apply_rpdo(int n, SdoServer::WriteTarget& device, std::int64_t now_ns, can::FrameSink& out);
  can::Frame build_tpdo(int n) const;
  void transmit(int n, const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out);
  void restart_tpdo(int n);

  ObjectDictionary& od_;
  std::array<RpdoBuffer, kCount> rpdo_{};
  std::array<std::uint8_t, kCount> tpdo_sync_counter_{};
  std::array<std::array<std::uint8_t, 8>, kCount> tpdo_last_{};
  std::array<bool, kCount> tpdo_sent_once_{};
  std::array<bool, kCount> tpdo_started_{};  // SYNC start value reached (or none set)
  std::array<std::int64_t, kCount> tpdo_last_sent_ns_{};
};

}  // namespace gantry::sim
