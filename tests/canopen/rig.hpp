#pragma once
// Wires a Master to FakeDrives in-process with an injected clock: frames the master pushes are
// delivered to every drive, the drives' answers go back to the master, until the bus is quiet.

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "fake_drive.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/master.hpp"

namespace gantry::canopen::testing {

inline MasterConfig gantry_config(std::vector<std::uint8_t> nodes = {1, 2, 3}) {
  MasterConfig c;
  c.node_id = 0x7F;
  c.cycle_period_us = 1000;
  c.heartbeat_period_ms = 100;
  c.drive_heartbeat_timeout_ns = 300'000'000;
  c.boot_timeout_ns = 2'000'000'000;
  c.sdo.timeout_ns = 100'000'000;
  c.sdo.retries = 1;
  for (auto n : nodes) {
    DriveSetup d;
    d.node_id = n;
    d.master_heartbeat_timeout_ms = 300;
    d.producer_heartbeat_ms = 100;
    d.following_error_window = 5000;
    c.drives.push_back(d);
  }
  return c;
}

class Rig {
 public:
  explicit Rig(const MasterConfig& config) : master(config) {
    for (const auto& d : config.drives) drives.push_back(std::make_unique<FakeDrive>(d.node_id));
  }

  Master master;
  std::vector<std::unique_ptr<FakeDrive>> drives;
  std::int64_t now = 0;
  std::vector<can::Frame> sent;  // everything the master sent, if recording
  bool record = true;
  bool heartbeats = true;  // let the drives produce their heartbeats

  FakeDrive& drive(std::size_t i) { return *drives[i]; }

  // Delivers what the master pushed, and the answers, until nothing moves.
  void deliver() {
    for (int round = 0; round < 16 && (!to_drives_.empty() || !to_master_.empty()); ++round) {
      for (const auto& f : to_drives_.frames()) {
        if (record) sent.push_back(f);
        for (auto& d : drives) d->on_frame(f, to_master_);
      }
      to_drives_.clear();
      for (const auto& f : to_master_.frames()) master.on_frame(f, now, to_drives_);
      to_master_.clear();
    }
  }

  void tick_drives() {
    if (!heartbeats) return;
    for (auto& d : drives) d->tick(now, to_master_);
  }

  void start() {
    master.start(now);
    for (auto& d : drives) d->boot_up(to_master_);
    deliver();
  }

  // Runs poll() in steps of dt until booted (or failed) or the time runs out.
  bool boot(std::int64_t timeout_ns = 5'000'000'000, std::int64_t dt = 1'000'000) {
    start();
    const std::int64_t end = now + timeout_ns;
    while (now < end) {
      master.poll(now, to_drives_);
      deliver();
      if (master.booted()) return true;
      if (master.boot_failed()) return false;
      now += dt;
      tick_drives();
    }
    return false;
  }

  void poll() {
    master.poll(now, to_drives_);
    deliver();
  }

  // One cycle at the next SYNC deadline: cycle(), deliver (drives answer the SYNC), poll().
  CycleReport cycle(std::span<const std::int32_t> targets = {}) {
    if (master.cycle_running()) now = master.next_cycle_deadline();
    tick_drives();
    const CycleReport r = master.cycle(now, targets, to_drives_);
    deliver();
    master.poll(now, to_drives_);
    deliver();
    return r;
  }

  void cycles(int n, std::span<const std::int32_t> targets = {}) {
    for (int i = 0; i < n; ++i) cycle(targets);
  }

  can::FrameBuffer<512>& to_drives() { return to_drives_; }
  can::FrameBuffer<512>& to_master() { return to_master_; }

  std::vector<Event> drain_events() {
    std::vector<Event> out;
    while (auto e = master.pop_event()) out.push_back(*e);
    return out;
  }

 private:
  can::FrameBuffer<512> to_drives_;
  can::FrameBuffer<512> to_master_;
};

}  // namespace gantry::canopen::testing
