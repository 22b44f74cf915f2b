// The rows of docs/bad-input.md for the configuration: each bad line of gantryd.toml tried on
// the parser, with the message it gives.

#include <grp.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bad_input_rows.hpp"
#include "control_client.hpp"
#include "gantry/can/frame_text.hpp"
#include "gantry/config/config.hpp"
#include "gantry/config/file_permissions.hpp"
#include "gantry/job_file.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/checksum.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "gantry/protocol/reply_text.hpp"
#include "gantry/runtime/control_socket.hpp"
#include "gantry/runtime/rt_thread.hpp"

namespace gantry::daemon::bad_input {

using protocol::ProtocolError;

namespace {

struct ConfigCase {
  std::string section;  // for the table
  std::string start;    // the line changed (its start); empty: a line put before line 1
  std::string line;     // its replacement (several lines, or none)
  std::string key;      // the key the message names
  bool at_line = true;  // the message names the changed line
  int drop = 1;         // lines replaced from `start` on (-1: to the end)
};

std::vector<ConfigCase> config_cases() {
  const char* vx = "velocity = 225        # mm/s";
  const char* ax = "acceleration = 2400   # mm/s^2";
  const char* jx = "jerk = 2400           # mm/s^3";
  return {
      {"[can]", "interface", "interface = 5", "can.interface"},
      {"[can]", "interface", "interface = \"\"", "can.interface"},
      {"[can]", "interface", "interface = \"can0123456789abc\"", "can.interface"},
      {"[can]", "bitrate", "bitrate = \"1M\"", "can.bitrate"},
      {"[can]", "bitrate", "bitrate = 1e6", "can.bitrate"},
      {"[can]", "bitrate", "bitrate = 9999", "can.bitrate"},
      {"[can]", "bitrate", "bitrate = 2000000", "can.bitrate"},
      {"[can]", "bitrate", "bitrate = 250000", "cycle.period_us", false},
      {"[can]", "bitrate", "bitrat = 1000000", "can.bitrat"},
      {"[cycle]", "period_us", "period_us = 1000.5", "cycle.period_us"},
      {"[cycle]", "period_us", "period_us = \"2000\"", "cycle.period_us"},
      {"[cycle]", "period_us", "period_us = 249", "cycle.period_us"},
      {"[cycle]", "period_us", "period_us = 100001", "cycle.period_us"},
      {"[cycle]", "period_us", "period_us = 1234", "cycle.period_us"},
      {"[cycle]", "period_us", "period_us = 500", "cycle.period_us"},
      {"[cycle]", "rt_priority", "rt_priority = 0", "cycle.rt_priority"},
      {"[cycle]", "rt_priority", "rt_priority = 100", "cycle.rt_priority"},
      {"[cycle]", "rt_priority", "rt_priority = \"high\"", "cycle.rt_priority"},
      {"[cycle]", "rt_cpu", "rt_cpu = -2", "cycle.rt_cpu"},
      {"[cycle]", "rt_cpu", "rt_cpu = 1024", "cycle.rt_cpu"},
      {"[cycle]", "rt_cpu", "rt_cpu = 1.0", "cycle.rt_cpu"},
      {"[cycle]", "ring_slots", "ring_slots = 15", "cycle.ring_slots"},
      {"[cycle]", "ring_slots", "ring_slots = 1048577", "cycle.ring_slots"},
      {"[cycle]", "ring_slots", "ring_slots = true", "cycle.ring_slots"},
      {"[cycle]", "period_us", "period = 2000", "cycle.period"},
      {"[protocol]", "base_id", "base_id = 0x67F", "protocol.base_id"},
      {"[protocol]", "base_id", "base_id = 0x6DF", "protocol.base_id"},
      {"[protocol]", "base_id", "base_id = \"0x680\"", "protocol.base_id"},
      {"[protocol]", "status_period_ms", "status_period_ms = 9", "protocol.status_period_ms"},
      {"[protocol]", "status_period_ms", "status_period_ms = 60001", "protocol.status_period_ms"},
      {"[protocol]", "status_period_ms", "status_period_ms = 0.5", "protocol.status_period_ms"},
      {"[protocol]", "bus_jobs", "bus_jobs = 1", "protocol.bus_jobs"},
      {"[protocol]", "bus_jobs", "bus_jobs = \"true\"", "protocol.bus_jobs"},
      {"[protocol]", "max_job_points", "max_job_points = 3", "protocol.max_job_points"},
      {"[protocol]", "max_job_points", "max_job_points = 1000001", "protocol.max_job_points"},
      {"[protocol]", "max_job_points", "max_job_points = 1000.0", "protocol.max_job_points"},
      {"[protocol]", "job_queue", "job_queue = -1", "protocol.job_queue"},
      {"[protocol]", "job_queue", "job_queue = 256", "protocol.job_queue"},
      {"[protocol]", "job_queue", "job_queue = \"4\"", "protocol.job_queue"},
      {"[protocol]", "job_queue", "queue = 4", "protocol.queue"},
      {"[protocol]", "max_job_segments", "max_job_segments = 0", "protocol.max_job_segments"},
      {"[protocol]", "max_job_segments", "max_job_segments = 10000001",
       "protocol.max_job_segments"},
      {"[protocol]", "max_job_segments", "max_job_segments = 1e5", "protocol.max_job_segments"},
      {"[protocol]", "max_job_segments", "max_job_segments = 998", "protocol.max_job_segments"},
      {"[protocol]", "max_job_duration_s", "max_job_duration_s = 0", "protocol.max_job_duration_s"},
      {"[protocol]", "max_job_duration_s", "max_job_duration_s = 1000001",
       "protocol.max_job_duration_s"},
      {"[protocol]", "max_job_duration_s", "max_job_duration_s = 3600.5",
       "protocol.max_job_duration_s"},
      {"[planning]", "jerk_ramp", "jerk_ramp = 0.3", "planning.jerk_ramp"},
      {"[planning]", "jerk_ramp", "jerk_ramp = 0", "planning.jerk_ramp"},
      {"[planning]", "jerk_ramp", "jerk_ramp = -0.01", "planning.jerk_ramp"},
      {"[planning]", "jerk_ramp", "jerk_ramp = \"0.01\"", "planning.jerk_ramp"},
      {"[planning]", "jerk_ramp", "ramp = 0.01", "planning.ramp"},
      {"[planning]", "jerk_ramp", "residual_tolerance = 0", "planning.residual_tolerance"},
      {"[planning]", "jerk_ramp", "windowed = \"on\"", "planning.windowed"},
      {"[planning]", "jerk_ramp", "windowed = \"sometimes\"", "planning.windowed"},
      {"[planning]", "jerk_ramp", "windowed_budget = -1", "planning.windowed_budget"},
      {"[planning]", "jerk_ramp", "windowed_budget = 1000001", "planning.windowed_budget"},
      {"[planning]", "jerk_ramp", "windowed_budget = 20.5", "planning.windowed_budget"},
      {"[access]", "bus_commands", "bus_commands = [\"stop\", \"jog\"]", "access.bus_commands"},
      {"[access]", "bus_commands", "bus_commands = [\"stop\", \"stop\"]", "access.bus_commands"},
      {"[access]", "bus_commands", "bus_commands = \"all\"", "access.bus_commands"},
      {"[access]", "bus_commands", "bus_commands = [1, 2]", "access.bus_commands"},
      {"[access]", "control_socket", "control_socket = \"gantryd.sock\"", "access.control_socket"},
      {"[access]", "control_socket", "control_socket = 5", "access.control_socket"},
      {"[access]", "control_group", "control_group = \"\"", "access.control_group"},
      {"[access]", "control_group", "group = \"gantryd\"", "access.group"},
      {"[trace]", "cycles = 30000", "cycles = -1", "trace.cycles"},
      {"[trace]", "cycles = 30000", "cycles = 2000001", "trace.cycles"},
      {"[trace]", "cycles = 30000", "cycles = 1.5", "trace.cycles"},
      {"[trace]", "cycles = 30000", "seconds = 1e9", "trace.seconds"},
      {"[trace]", "cycles = 30000", "seconds = -1.0", "trace.seconds"},
      {"[trace]", "cycles = 30000", "seconds = \"30\"", "trace.seconds"},
      {"[trace]", "cycles = 30000", "cycles = 100\nseconds = 0.1", "trace.seconds", false, 1},
      {"[trace]", "cycles = 30000", "length = 100", "trace.length"},
      {"[trace]", "cycles = 30000", "settle_cycles = -1", "trace.settle_cycles"},
      {"[jog]", "deadman_ms = 200", "deadman_ms = 19", "jog.deadman_ms"},
      {"[jog]", "deadman_ms = 200", "deadman_ms = 5001", "jog.deadman_ms"},
      {"[jog]", "deadman_ms = 200", "deadman_ms = \"200\"", "jog.deadman_ms"},
      {"[jog]", "deadman_ms = 200", "timeout_ms = 200", "jog.timeout_ms"},
      {"[canopen]", "master_node_id", "master_node_id = 0", "canopen.master_node_id"},
      {"[canopen]", "master_node_id", "master_node_id = 128", "canopen.master_node_id"},
      {"[canopen]", "master_node_id", "master_node_id = \"127\"", "canopen.master_node_id"},
      {"[canopen]", "master_node_id", "master_node_id = 1", "axes.x.node_id", false},
      {"[canopen]", "master_node_id", "node_id = 127", "canopen.node_id"},
      {"[canopen]", "boot_retry_ms", "boot_retry_ms = -1", "canopen.boot_retry_ms"},
      {"[canopen]", "boot_retry_ms", "boot_retry_ms = 60001", "canopen.boot_retry_ms"},
      {"[canopen]", "boot_retry_max_ms", "boot_retry_max_ms = 100", "canopen.boot_retry_max_ms"},
      {"[heartbeat]", "master_producer_ms", "master_producer_ms = 9",
       "heartbeat.master_producer_ms"},
      {"[heartbeat]", "master_producer_ms", "master_producer_ms = 65536",
       "heartbeat.master_producer_ms"},
      {"[heartbeat]", "master_producer_ms", "master_producer_ms = \"100\"",
       "heartbeat.master_producer_ms"},
      {"[heartbeat]", "master_producer_ms", "master_producer_ms = 300",
       "heartbeat.drive_consumer_ms", false},
      {"[heartbeat]", "drive_consumer_ms", "drive_consumer_ms = 9", "heartbeat.drive_consumer_ms"},
      {"[heartbeat]", "drive_consumer_ms", "drive_consumer_ms = 65536",
       "heartbeat.drive_consumer_ms"},
      {"[heartbeat]", "drive_consumer_ms", "drive_consumer_ms = 100",
       "heartbeat.drive_consumer_ms"},
      {"[heartbeat]", "drive_consumer_ms", "drive_consumer_ms = 300.0",
       "heartbeat.drive_consumer_ms"},
      {"[heartbeat]", "drive_producer_ms", "drive_producer_ms = 9", "heartbeat.drive_producer_ms"},
      {"[heartbeat]", "drive_producer_ms", "drive_producer_ms = 65536",
       "heartbeat.drive_producer_ms"},
      {"[heartbeat]", "drive_producer_ms", "drive_producer_ms = false",
       "heartbeat.drive_producer_ms"},
      {"[heartbeat]", "drive_producer_ms", "drive_period_ms = 100", "heartbeat.drive_period_ms"},
      {"[supervision]", "following_error_mm", "following_error_mm = 0",
       "supervision.following_error_mm"},
      {"[supervision]", "following_error_mm", "following_error_mm = -1.0",
       "supervision.following_error_mm"},
      {"[supervision]", "following_error_mm", "following_error_mm = nan",
       "supervision.following_error_mm"},
      {"[supervision]", "following_error_mm", "following_error_mm = inf",
       "supervision.following_error_mm"},
      {"[supervision]", "following_error_mm", "following_error_mm = \"1.0\"",
       "supervision.following_error_mm"},
      {"[supervision]", "tpdo_silence_cycles", "tpdo_silence_cycles = 0",
       "supervision.tpdo_silence_cycles"},
      {"[supervision]", "tpdo_silence_cycles", "tpdo_silence_cycles = 1001",
       "supervision.tpdo_silence_cycles"},
      {"[supervision]", "tpdo_silence_cycles", "tpdo_silence_cycles = 2.5",
       "supervision.tpdo_silence_cycles"},
      {"[supervision]", "tpdo_silence_cycles", "tpdo_cycles = 3", "supervision.tpdo_cycles"},
      {"[axes.x]", "node_id = 1", "node_id = 0", "axes.x.node_id"},
      {"[axes.x]", "node_id = 1", "node_id = 1\nmodes = 4.0", "axes.x.modes", false},
      {"[axes.x]", "node_id = 1", "node_id = 1\nmodes = [{frequency = 4.0}]",
       "axes.x.modes[0].damping", false},
      {"[axes.x]", "node_id = 1", "node_id = 1\nmodes = [{frequency = 600, damping = 0.02}]",
       "axes.x.modes[0].frequency", false},
      {"[axes.x]", "node_id = 1", "node_id = 1\nmodes = [{frequency = 4, damping = 1}]",
       "axes.x.modes[0].damping", false},
      {"[axes.x]", "node_id = 1",
       "node_id = 1\nmodes = [{frequency = 4, damping = 0.02, robust = 1}]",
       "axes.x.modes[0].robust", false},
      {"[axes.x]", "node_id = 1",
       "node_id = 1\nmodes = [{frequency = 4, damping = 0.02, band = -0.1}]",
       "axes.x.modes[0].band", false},
      {"[axes.x]", "node_id = 1", "node_id = 128", "axes.x.node_id"},
      {"[axes.x]", "node_id = 1", "node_id = \"1\"", "axes.x.node_id"},
      {"[axes.y]", "node_id = 2", "node_id = 1", "axes.y.node_id"},
      {"[axes.x]", "counts_per_mm", "counts_per_mm = 0", "axes.x.counts_per_mm"},
      {"[axes.x]", "counts_per_mm", "counts_per_mm = -1000.0", "axes.x.counts_per_mm"},
      {"[axes.x]", "counts_per_mm", "counts_per_mm = nan", "axes.x.counts_per_mm"},
      {"[axes.x]", "counts_per_mm", "counts_per_mm = inf", "axes.x.counts_per_mm"},
      {"[axes.x]", "counts_per_mm", "counts_per_mm = \"1000\"", "axes.x.counts_per_mm"},
      {"[axes.x]", "counts_per_mm", "counts_per_mm = 1e7", "axes.x.min_mm/max_mm", false},
      {"[axes.x]", "sign = 1", "sign = 0", "axes.x.sign"},
      {"[axes.x]", "sign = 1", "sign = 2", "axes.x.sign"},
      {"[axes.x]", "sign = 1", "sign = -2", "axes.x.sign"},
      {"[axes.x]", "sign = 1", "sign = 1.0", "axes.x.sign"},
      {"[axes.x]", "offset_counts", "offset_counts = 2147483648", "axes.x.offset_counts"},
      {"[axes.x]", "offset_counts", "offset_counts = -2147483649", "axes.x.offset_counts"},
      {"[axes.x]", "offset_counts", "offset_counts = 0.5", "axes.x.offset_counts"},
      {"[axes.x]", "offset_counts", "offset_counts = 2147483647", "axes.x.min_mm/max_mm", false},
      {"[axes.x]", "min_mm", "min_mm = \"0\"", "axes.x.min_mm"},
      {"[axes.x]", "min_mm", "min_mm = nan", "axes.x.min_mm"},
      {"[axes.x]", "min_mm", "min_mm = 400.0", "axes.x.max_mm", false},
      {"[axes.x]", "max_mm", "max_mm = -inf", "axes.x.max_mm"},
      {"[axes.x]", "max_mm", "max_mm = 0.0", "axes.x.max_mm"},
      {"[axes.x]", "max_mm", "max_mm = 1e300", "axes.x.min_mm/max_mm"},
      {"[axes.x]", vx, "velocity = 0", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = -225", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = nan", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = inf", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = \"fast\"", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = [10, 20]", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = [-10, 0]", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = [-10]", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = [-10, 20, 30]", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = [-inf, 10]", "axes.x.velocity"},
      {"[axes.x]", vx, "velocity = [-10, \"a\"]", "axes.x.velocity"},
      {"[axes.x]", ax, "acceleration = 0", "axes.x.acceleration"},
      {"[axes.x]", ax, "acceleration = [-2400, nan]", "axes.x.acceleration"},
      {"[axes.x]", jx, "jerk = -5", "axes.x.jerk"},
      {"[axes.x]", jx, "jerk = true", "axes.x.jerk"},
      {"[axes.x]", vx, "velocty = 225", "axes.x.velocty"},
      {"[axes.x]", jx, "homing_method = 36\njerk = 2400", "axes.x.homing_method"},
      {"[axes.x]", jx, "homing_speed_to_switch = 300\njerk = 2400",
       "axes.x.homing_speed_to_switch"},
      {"[axes.x]", jx, "homing_speed_to_zero = 20\njerk = 2400", "axes.x.homing_speed_to_zero"},
      {"[axes.x]", jx, "homing_acceleration = 5000\njerk = 2400", "axes.x.homing_acceleration"},
      {"[axes.x]", jx, "home_offset_mm = 1e7\njerk = 2400", "axes.x.home_offset_mm"},
      {"[axes.x]", jx, "homing_timeout_s = 0\njerk = 2400", "axes.x.homing_timeout_s"},
      {"[axes.x]", jx, "require_homing = 1\njerk = 2400", "axes.x.require_homing"},
      {"[axes.x] without", "node_id = 1", "", "axes.x.node_id", false},
      {"[axes.x] without", "counts_per_mm", "", "axes.x.counts_per_mm", false},
      {"[axes.x] without", "min_mm", "", "axes.x.min_mm", false},
      {"[axes.x] without", "max_mm", "", "axes.x.max_mm", false},
      {"[axes.x] without", vx, "", "axes.x.velocity", false},
      {"[axes.x] without", ax, "", "axes.x.acceleration", false},
      {"[axes.x] without", jx, "", "axes.x.jerk", false},
      {"an [axes] table without an axis", "# One table per axis", "[axes]", "axes", true, -1},
      {"without any axis table", "# One table per axis", "", "axes", false, -1},
      {"instead of the axis tables:", "[axes.x]", "[axes]\nx = 5", "axes.x", false, -1},
      {"a section that is not a table", "[can]", "can = 5", "can", true, 3},
      {"top level", "", "debug = true", "debug"},
      {"an unknown table", "[supervision]", "[supervisor]", "supervisor"},
      {"an unknown axis", "[axes.z]", "[axes.w]", "axes.w"},
      {"[drives.<node>]", "", "[drives.9]\neds = \"drive.eds\"", "drives.9", false},
      {"[drives.<node>]", "", "[drives.two]\neds = \"drive.eds\"", "drives.two", false},
      {"[drives.<node>]", "", "[drives.2]\neds = 5", "drives.2.eds", false},
      {"[drives.<node>]", "", "[drives.2]\neds = \"\"", "drives.2.eds", false},
      {"[drives.<node>]", "", "[drives.2]\nedsfile = \"drive.eds\"", "drives.2.edsfile", false},
      {"[drives.<node>]", "", "[drives.2]\nsdo = 5", "drives.2.sdo", false},
      {"[[drives.<node>.sdo]]", "", "[[drives.2.sdo]]\nindex = 0x2000\nsubindex = 1\nvalue = 5",
       "drives.2.sdo.size", false},
      {"[[drives.<node>.sdo]]", "",
       "[[drives.2.sdo]]\nindex = 0x2000\nsubindex = 1\nvalue = 300\nsize = 1",
       "drives.2.sdo.value", false},
      {"[[drives.<node>.sdo]]", "",
       "[[drives.2.sdo]]\nindex = 0x2000\nsubindex = 1\nvalue = 5\nsize = 3", "drives.2.sdo.size",
       false},
      {"[[drives.<node>.sdo]]", "",
       "[[drives.2.sdo]]\nindex = 0x6040\nsubindex = 0\nvalue = 15\nsize = 2", "drives.2.sdo.index",
       false},
      {"[[drives.<node>.sdo]]", "",
       "[[drives.2.sdo]]\nindex = 0x1017\nsubindex = 0\nvalue = 0\nsize = 2", "drives.2.sdo.index",
       false},
      {"[[drives.<node>.sdo]]", "", "[[drives.2.sdo]]\nindex = 0x2000\nsubindex = 1\nsize = 1",
       "drives.2.sdo.value", false},
      {"a syntax error:", "interface", "interface = \"can0", "", true},
      {"a syntax error:", "bitrate", "bitrate =", "", true},
      {"a syntax error:", "bitrate", "bitrate = 1000000\nbitrate = 500000", "", false},
      {"a syntax error:", "[supervision]", "[can]", "", true},
      {"a syntax error:", vx, "velocity = [-225, 225", "", false},
      {"a syntax error:", "interface", "interface = \"can\xff\"", "", true},
  };
}

std::string shown_line(const std::string& s) {
  std::string out;
  for (char ch : s) {
    if (ch == '\n') {
      out += "; ";
    } else if (static_cast<unsigned char>(ch) >= 0x80) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02X", static_cast<unsigned char>(ch));
      out += b;
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace

Rows config_rows() {
  Rows rows;
  const std::string example = example_text();
  for (const auto& c : config_cases()) {
    SCOPED_TRACE(c.section + " " + c.line);
    const Edited e = edit(example, c.start, c.line, c.drop);
    auto r = config::parse_config(e.text, "gantryd.toml");
    EXPECT_FALSE(r.is_ok());
    if (r.is_ok()) continue;
    const std::string& m = r.error().message;
    EXPECT_EQ(m.rfind("gantryd.toml", 0), 0u) << m;
    if (!c.key.empty()) {
      EXPECT_NE(m.find(": " + c.key + ": "), std::string::npos) << m;
    }
    if (c.at_line) {
      EXPECT_EQ(m.rfind("gantryd.toml:" + std::to_string(e.line) + ": ", 0), 0u) << m;
    }
    // The parser keeps no state: the example parses right after.
    EXPECT_TRUE(config::parse_config(example, "gantryd.toml").is_ok());
    std::string input;
    if (c.section == "[axes.x] without") {
      input = "`[axes.x]` without " + code_span(c.start.substr(0, c.start.find(' ')));
    } else if (c.line.empty()) {
      input = c.section + " (" + code_span(shown_line(c.start)) + " and what follows removed)";
    } else {
      input = (c.section.front() == '[' ? code_span(c.section) : c.section) + " " +
              code_span(shown_line(c.line));
    }
    rows.push_back({input, "configuration parser", code_span(shown_line(m))});
  }
  {  // An empty file.
    auto r = config::parse_config("", "gantryd.toml");
    EXPECT_FALSE(r.is_ok());
    if (!r.is_ok()) {
      rows.push_back({"an empty file", "configuration parser", code_span(r.error().message)});
    }
  }
  return rows;
}

// --- gantryd's start-up: the real binary --------------------------------------------------------

}  // namespace gantry::daemon::bad_input
