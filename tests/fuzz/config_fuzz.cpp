// The configuration parser on arbitrary bytes: every text becomes a configuration or an error
// that names the file, never a crash, a hang or a sanitizer report; and a configuration it
// accepts keeps every range docs/configuration.md promises, so nothing downstream (the CANopen
// master, the machine check, the bus-load check) is handed a value it was told cannot happen.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string_view>

#include "gantry/config/bus_load.hpp"
#include "gantry/config/config.hpp"
#include "gantry/protocol/axes.hpp"
#include "gantry/protocol/ids.hpp"
#include "gantry/protocol/machine_envelope.hpp"

namespace {

using gantry::daemon::config::Config;

bool in(double v, double lo, double hi) { return v >= lo && v <= hi; }

bool limit_ok(double lo, double hi) {
  return std::isfinite(lo) && std::isfinite(hi) && lo < 0.0 && hi > 0.0;
}

bool holds_the_documented_ranges(const Config& c) {
  namespace proto = gantry::daemon::protocol;
  if (c.interface.empty() || c.interface.size() > 15) return false;
  if (!in(c.bitrate, 10'000, 1'000'000) || !in(c.cycle_period_us, 250, 100'000)) return false;
  if (!in(c.rt_priority, 1, 99) || !in(c.rt_cpu, -1, 1023) || !in(c.ring_slots, 16, 1 << 20)) {
    return false;
  }
  if (!proto::valid_base_id(c.protocol_base_id) || !in(c.status_period_ms, 10, 60'000)) {
    return false;
  }
  if (!in(c.max_job_points, 4, 1'000'000) || !in(c.job_queue, 0, 255)) return false;
  if (!in(c.max_job_segments, 1, 10'000'000) || c.max_job_segments < c.max_job_points - 1 ||
      !in(c.max_job_duration_s, 1, 1'000'000)) {
    return false;
  }
  if (!c.control_socket.empty() &&
      (c.control_socket.front() != '/' || c.control_socket.size() > 107)) {
    return false;
  }
  if (c.control_group.empty() || c.control_group.size() > 32) return false;
  if (!in(c.master_node_id, 1, 127)) return false;
  if (!in(c.master_heartbeat_ms, 10, 65535) || !in(c.drive_producer_heartbeat_ms, 10, 65535) ||
      c.drive_consumer_heartbeat_ms <= c.master_heartbeat_ms) {
    return false;
  }
  if (!(std::isfinite(c.following_error_mm) && c.following_error_mm > 0.0)) return false;
  if (!in(c.tpdo_silence_cycles, 1, 1000)) return false;
  if (c.axes.empty() || c.axes.size() > gantry::daemon::protocol::kMaxAxes) return false;
  for (std::size_t i = 0; i < c.axes.size(); ++i) {
    const auto& a = c.axes[i];
    // Named from kAxisNames, in its order.
    const auto& names = gantry::daemon::protocol::kAxisNames;
    const auto at = std::find(names.begin(), names.end(), a.name);
    if (at == names.end()) return false;
    if (i > 0 && std::find(names.begin(), names.end(), c.axes[i - 1].name) >= at) return false;
    if (!in(a.node_id, 1, 127) || a.node_id == c.master_node_id) return false;
    for (std::size_t j = 0; j < i; ++j) {
      if (c.axes[j].node_id == a.node_id) return false;
    }
    if (!(std::isfinite(a.scale.counts_per_mm) && a.scale.counts_per_mm > 0.0)) return false;
    if (a.scale.sign != 1 && a.scale.sign != -1) return false;
    if (!(std::isfinite(a.min_mm) && std::isfinite(a.max_mm) && a.min_mm < a.max_mm)) return false;
    if (!a.scale.to_counts(a.min_mm) || !a.scale.to_counts(a.max_mm)) return false;
    if (!limit_ok(a.limits.v_min, a.limits.v_max) || !limit_ok(a.limits.a_min, a.limits.a_max) ||
        !limit_ok(a.limits.j_min, a.limits.j_max)) {
      return false;
    }
  }
  gantry::daemon::config::BusLoadInput b;
  b.drives = static_cast<int>(c.axes.size());
  b.bitrate = c.bitrate;
  b.cycle_period_us = c.cycle_period_us;
  b.master_heartbeat_ms = c.master_heartbeat_ms;
  b.drive_heartbeat_ms = c.drive_producer_heartbeat_ms;
  return gantry::daemon::config::bus_load(b).load <= gantry::daemon::config::kBusLoadLimit;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace cfg = gantry::daemon::config;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto r = cfg::parse_config(text, "fuzz.toml");
  if (!r) {
    // Every refusal names the file (then the line and the key where there is one).
    if (r.error().message.rfind("fuzz.toml", 0) != 0) __builtin_trap();
    return 0;
  }
  const Config& c = r.value().config;
  if (!holds_the_documented_ranges(c)) __builtin_trap();
  // What the daemon derives from it at start-up must be computable for any accepted file.
  const auto settings = cfg::axis_group_settings(c);
  const int axes = static_cast<int>(c.axes.size());
  if (settings.assembler.machine.axes() != axes) __builtin_trap();
  // The 0x6065 window: at least one count, and never 0xFFFFFFFF (which switches supervision off).
  for (int a = 0; a < axes; ++a) {
    const std::uint32_t w = c.following_error_counts(a);
    if (w == 0 || w == 0xFFFFFFFFu) __builtin_trap();
  }
  // The machine check runs against its envelope: the origin job is inside or cleanly refused.
  gantry::PlanRequest job;
  job.via_points = Eigen::MatrixXd::Zero(2, axes);
  job.limits = settings.assembler.machine.limits;
  (void)gantry::daemon::protocol::check_job(job, settings.assembler.machine);
  return 0;
}
