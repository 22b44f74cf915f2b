// The configuration: the shipped example parses to the documented values; every error names the
// file, the line and the key; the bus-load check refuses and warns; the permission check.

#include "gantry/config/config.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "gantry/config/bus_load.hpp"
#include "gantry/config/file_permissions.hpp"
#include "gantry/job_file.hpp"
#include "session_machine.hpp"

namespace gantry::daemon::config {
namespace {

std::string example() {
  std::ifstream in(GANTRY_EXAMPLE_CONFIG);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The example with one line replaced (by its start) or appended.
std::string with(const std::string& start, const std::string& replacement) {
  std::istringstream in(example());
  std::string out, line;
  bool done = false;
  while (std::getline(in, line)) {
    if (!done && line.rfind(start, 0) == 0) {
      out += replacement + "\n";
      done = true;
    } else {
      out += line + "\n";
    }
  }
  EXPECT_TRUE(done) << start;
  return out;
}

std::string error_of(const std::string& text) {
  auto r = parse_config(text, "gantryd.toml");
  EXPECT_FALSE(r.is_ok());
  return r.is_ok() ? "" : r.error().message;
}

TEST(Config, TheExampleParses) {
  auto r = parse_config(example(), "systemd/gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  EXPECT_TRUE(r.value().warnings.empty());
  const Config& c = r.value().config;
  EXPECT_EQ(c.interface, "can0");
  EXPECT_FALSE(c.inprocess());
  EXPECT_EQ(c.bitrate, 1000000u);
  EXPECT_EQ(c.cycle_period_us, 2000u);
  EXPECT_EQ(c.rt_priority, 80);
  EXPECT_EQ(c.rt_cpu, 1);
  EXPECT_EQ(c.ring_slots, 4096u);
  EXPECT_EQ(c.protocol_base_id, 0x680u);
  EXPECT_EQ(c.status_period_ms, 500u);
  EXPECT_TRUE(c.bus_jobs);
  EXPECT_EQ(c.max_job_points, 1000);
  EXPECT_EQ(c.job_queue, 4);
  EXPECT_EQ(c.master_node_id, 127);
  EXPECT_EQ(c.drive_consumer_heartbeat_ms, 300);
  EXPECT_EQ(c.tpdo_silence_cycles, 3);
  ASSERT_EQ(c.axes.size(), 3u);
  EXPECT_EQ(c.axes[1].node_id, 2);
  EXPECT_EQ(c.axes[1].scale.sign, -1);
  EXPECT_EQ(c.axes[2].scale.counts_per_mm, 2000.0);
  EXPECT_EQ(c.following_error_counts(2), 2000u);
  // The protocol tests use the same machine (tests/support/session_machine.hpp).
  const auto m = c.machine();
  const auto t = test::example_machine();
  EXPECT_EQ(m.workspace_min, t.workspace_min);
  EXPECT_EQ(m.workspace_max, t.workspace_max);
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(m.limits.axes[a].v_max, t.limits.axes[a].v_max);
    EXPECT_EQ(m.limits.axes[a].a_min, t.limits.axes[a].a_min);
    EXPECT_EQ(m.limits.axes[a].j_max, t.limits.axes[a].j_max);
  }
}

TEST(Config, GivesTheStateMachineItsSettings) {
  auto r = parse_config(with("base_id", "base_id = 0x6A0"), "gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const motion::AxisGroupSettings s = axis_group_settings(r.value().config);
  EXPECT_EQ(s.ids.command(), 0x6A0u);
  EXPECT_EQ(s.ids.reply(), 0x6A1u);
  EXPECT_EQ(s.assembler.machine.caps.max_points, 1000);
  EXPECT_EQ(s.assembler.machine.caps.max_segments, 100000);
  EXPECT_EQ(s.assembler.machine.caps.max_duration_s, 86400.0);
  EXPECT_TRUE(s.bus_access.jobs);
  for (bool listed : s.bus_access.listed) EXPECT_TRUE(listed);
  EXPECT_EQ(s.queue_length, 4);
  EXPECT_EQ(s.assembler.machine.workspace_max[1], 300.0);
}

// [planning] jerk_ramp reaches every bus job through the assembler; a job file's own
// [options] jerk_ramp is marked so gantryd keeps it instead of the configuration's.
TEST(Config, JerkRampReachesBusJobsAndJobFilesKeepTheirOwn) {
  auto r = parse_config(with("jerk_ramp", "jerk_ramp = 0.02"), "gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  EXPECT_EQ(r.value().config.jerk_ramp, 0.02);
  EXPECT_EQ(axis_group_settings(r.value().config).assembler.jerk_ramp, 0.02);
  const std::string pts = "points = [[0,0,0],[10,10,1]]\n";
  auto own = parse_job_file(pts + "[options]\njerk_ramp = 0.1\n", "job.toml");
  ASSERT_TRUE(own.is_ok()) << own.error().message;
  EXPECT_TRUE(own.value().has_jerk_ramp);
  EXPECT_EQ(own.value().request.options.jerk_ramp, 0.1);
  auto none = parse_job_file(pts, "job.toml");
  ASSERT_TRUE(none.is_ok()) << none.error().message;
  EXPECT_FALSE(none.value().has_jerk_ramp);
}

// [planning] windowed_budget reaches every bus job through the assembler (and so the plan); a
// job file's own [options] windowed_budget is marked so gantryd keeps it; bad values are refused
// with the key and the range.
TEST(Config, WindowedBudgetReachesBusJobsAndIsValidated) {
  auto r = parse_config(with("jerk_ramp", "windowed_budget = 20"), "gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  EXPECT_EQ(r.value().config.windowed_budget, 20);
  EXPECT_EQ(axis_group_settings(r.value().config).assembler.windowed_budget, 20);
  auto plain = parse_config(with("jerk_ramp", ""), "gantryd.toml");
  ASSERT_TRUE(plain.is_ok()) << plain.error().message;
  EXPECT_EQ(plain.value().config.windowed_budget, 0);
  for (const char* bad : {"windowed_budget = -1", "windowed_budget = 1000001",
                          "windowed_budget = 20.5", "windowed_budget = \"20\""}) {
    auto e = parse_config(with("jerk_ramp", bad), "gantryd.toml");
    ASSERT_FALSE(e.is_ok()) << bad;
    EXPECT_NE(e.error().message.find("planning.windowed_budget: must be"), std::string::npos)
        << e.error().message;
  }
}

// [planning] windowed: "auto" (the default) or "off" reaches every bus job; "on" would refuse
// every job it cannot window and is refused; a job file's own [options] windowed is marked.
TEST(Config, WindowingReachesBusJobsAndOnlyAutoOrOffIsTaken) {
  auto off = parse_config(with("jerk_ramp", "windowed = \"off\""), "gantryd.toml");
  ASSERT_TRUE(off.is_ok()) << off.error().message;
  EXPECT_EQ(off.value().config.windowing, PlanOptions::Windowing::kOff);
  EXPECT_EQ(axis_group_settings(off.value().config).assembler.windowing,
            PlanOptions::Windowing::kOff);
  auto plain = parse_config(with("jerk_ramp", ""), "gantryd.toml");
  ASSERT_TRUE(plain.is_ok()) << plain.error().message;
  EXPECT_EQ(plain.value().config.windowing, PlanOptions::Windowing::kAuto);
  for (const char* bad : {"windowed = \"on\"", "windowed = \"sometimes\"", "windowed = 1"}) {
    auto e = parse_config(with("jerk_ramp", bad), "gantryd.toml");
    ASSERT_FALSE(e.is_ok()) << bad;
    EXPECT_NE(e.error().message.find("planning.windowed: must be \"auto\" or \"off\""),
              std::string::npos)
        << e.error().message;
  }
  const std::string pts = "points = [[0,0,0],[10,10,1]]\n";
  auto own = parse_job_file(pts + "[options]\nwindowed = \"auto\"\n", "job.toml");
  ASSERT_TRUE(own.is_ok()) << own.error().message;
  EXPECT_TRUE(own.value().has_windowing);
  auto none = parse_job_file(pts, "job.toml");
  ASSERT_TRUE(none.is_ok()) << none.error().message;
  EXPECT_FALSE(none.value().has_windowing);
  EXPECT_FALSE(none.value().has_windowed_budget);
}

// [axes.<name>] modes: inline tables or [[axes.<name>.modes]] (the same TOML), each acting on its
// own axis; they and [planning] residual_tolerance reach the assembler, which gives them to every
// one-cycle bus job.
TEST(Config, VibrationModesPerAxisReachTheAssembler) {
  std::string both = with("[axes.y]", "[axes.y]\nmodes = [{frequency = 4.0, damping = 0.02}]");
  both.replace(both.find("jerk_ramp = "), 0, "residual_tolerance = 0.002\n");
  both +=
      "\n[[axes.z.modes]]\nfrequency = 8.5\ndamping = 0.05\n"
      "[[axes.z.modes]]\nfrequency = 30\ndamping = 0\n";
  // Both forms in one file.
  auto r = parse_config(both, "gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const Config& c = r.value().config;
  ASSERT_EQ(c.axes[1].modes.size(), 1u);
  EXPECT_EQ(c.axes[1].modes[0].frequency_hz, 4.0);
  EXPECT_EQ(c.axes[1].modes[0].damping, 0.02);
  EXPECT_EQ(c.axes[1].modes[0].axes, std::vector<int>{1});
  ASSERT_EQ(c.axes[2].modes.size(), 2u);
  EXPECT_EQ(c.axes[2].modes[1].frequency_hz, 30.0);
  EXPECT_EQ(c.axes[2].modes[1].axes, std::vector<int>{2});
  EXPECT_TRUE(c.axes[0].modes.empty());
  const auto s = axis_group_settings(c);
  ASSERT_EQ(s.assembler.suppress_modes.size(), 3u);
  EXPECT_EQ(s.assembler.suppress_modes[0].axes, std::vector<int>{1});
  EXPECT_EQ(s.assembler.suppress_modes[1].frequency_hz, 8.5);
  EXPECT_EQ(s.assembler.residual_tolerance, 0.002);
  // Without the keys: no modes, the planner's default tolerance (1 um).
  auto plain = parse_config(example(), "gantryd.toml");
  ASSERT_TRUE(plain.is_ok());
  EXPECT_TRUE(axis_group_settings(plain.value().config).assembler.suppress_modes.empty());
  EXPECT_EQ(plain.value().config.residual_tolerance, 1e-3);
}

TEST(Config, VibrationModeErrorsNameTheKey) {
  auto y = [](const std::string& modes) { return with("[axes.y]", "[axes.y]\nmodes = " + modes); };
  EXPECT_EQ(error_of(y("4.0")),
            "gantryd.toml:76: axes.y.modes: must be an array of tables: modes = [{frequency = "
            "4.0, damping = 0.02}] or [[axes.y.modes]] tables");
  EXPECT_EQ(error_of(y("[{frequency = 4.0}]")),
            "gantryd.toml:76: axes.y.modes[0].damping: missing (the damping ratio, within [0, 1))");
  EXPECT_EQ(error_of(y("[{damping = 0.1}]")),
            "gantryd.toml:76: axes.y.modes[0].frequency: missing (the natural frequency [Hz])");
  EXPECT_EQ(
      error_of(y("[{frequency = 4.0, damping = 1.0}]")),
      "gantryd.toml:76: axes.y.modes[0].damping: must be a damping ratio within [0, 1), got 1");
  EXPECT_EQ(error_of(y("[{frequency = -4.0, damping = 0.1}]")),
            "gantryd.toml:76: axes.y.modes[0].frequency: must be positive");
  // The example's cycle is 2 ms: 250 Hz is the highest frequency its setpoints can shape.
  EXPECT_EQ(error_of(y("[{frequency = 4.0, damping = 0.1}, {frequency = 250, damping = 0.1}]")),
            "gantryd.toml:76: axes.y.modes[1].frequency: must be below half the cycle's "
            "frequency (250 Hz at cycle.period_us 2000): the setpoints cannot shape the motion "
            "above it");
  EXPECT_EQ(error_of(y("[{frequency = 4.0, damping = 0.1, axes = [\"x\"]}]")),
            "gantryd.toml:76: axes.y.modes[0].axes: unknown key (expected one of: band, damping, "
            "frequency, robust)");
  EXPECT_EQ(error_of(y("[{frequency = 4.0, damping = 0.1, robust = 1}]")),
            "gantryd.toml:76: axes.y.modes[0].robust: must be true or false");
  // The robust variant (docs/vibration.md) per mode.
  auto robust =
      parse_config(y("[{frequency = 4.0, damping = 0.1, robust = true}]"), "gantryd.toml");
  ASSERT_TRUE(robust.is_ok()) << robust.error().message;
  ASSERT_EQ(robust.value().config.axes[1].modes.size(), 1u);
  EXPECT_TRUE(robust.value().config.axes[1].modes[0].robust);
  EXPECT_TRUE(axis_group_settings(robust.value().config).assembler.suppress_modes[0].robust);
  EXPECT_EQ(error_of(with("jerk_ramp", "residual_tolerance = 0")),
            "gantryd.toml:31: planning.residual_tolerance: must be positive");
}

TEST(Config, JobFilesAreCheckedAgainstTheMachine) {
  auto r = parse_config(example(), "gantryd.toml");
  ASSERT_TRUE(r.is_ok());
  const auto machine = r.value().config.machine();
  auto job = parse_job_file("method = \"5455\"\npoints = [[0,0,0],[10,10,1],[20,20,2],[30,30,3]]\n",
                            "job.toml");
  ASSERT_TRUE(job.is_ok()) << job.error().message;
  EXPECT_FALSE(protocol::check_job(job.value(), machine));  // no limits: the machine's
  job.value().has_limits = true;
  job.value().request.limits = Limits::symmetric(3, 300.0, 1000.0, 1000.0);
  auto v = protocol::check_job(job.value(), machine);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, protocol::ProtocolError::kAboveMachineLimit);
  job.value().request.limits = Limits::symmetric(3, 100.0, 1000.0, 1000.0);
  job.value().request.via_points(3, 2) = 130.0;
  v = protocol::check_job(job.value(), machine);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, protocol::ProtocolError::kOutsideWorkspace);
  EXPECT_EQ(v->point, 3);
  EXPECT_EQ(v->axis, 2);
}

TEST(Config, DefaultsApplyToLeftOutSections) {
  std::string text =
      "[axes.x]\nnode_id = 1\ncounts_per_mm = 1000\nmin_mm = 0\nmax_mm = 10\n"
      "velocity = 1\nacceleration = 1\njerk = [-1, 2]\n"
      "[axes.y]\nnode_id = 2\ncounts_per_mm = 1000\nmin_mm = 0\nmax_mm = 10\n"
      "velocity = 1\nacceleration = 1\njerk = 1\n"
      "[axes.z]\nnode_id = 3\ncounts_per_mm = 1000\nmin_mm = 0\nmax_mm = 10\n"
      "velocity = 1\nacceleration = 1\njerk = 1\n";
  auto r = parse_config(text, "min.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const Config& c = r.value().config;
  EXPECT_EQ(c.cycle_period_us, 1000u);
  EXPECT_EQ(c.interface, "can0");
  EXPECT_EQ(c.axes[0].limits.j_min, -1.0);
  EXPECT_EQ(c.axes[0].limits.j_max, 2.0);
  // 1 ms with three drives at 1 Mbit/s: about 75 %, a warning.
  ASSERT_EQ(r.value().warnings.size(), 1u);
  EXPECT_NE(r.value().warnings[0].find("75 %"), std::string::npos) << r.value().warnings[0];
}

TEST(Config, BootRetriesHaveDefaultsAndAreChecked) {
  auto r = parse_config(example(), "gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  EXPECT_EQ(r.value().config.boot_retry_ms, 500u);
  EXPECT_EQ(r.value().config.boot_retry_max_ms, 5000u);
  // A first wait above the default longest raises the longest with it.
  std::string text = with("boot_retry_max_ms", "# no longest wait given");
  text.replace(text.find("boot_retry_ms = 500"), 19, "boot_retry_ms = 8000");
  auto longer = parse_config(text, "gantryd.toml");
  ASSERT_TRUE(longer.is_ok()) << longer.error().message;
  EXPECT_EQ(longer.value().config.boot_retry_max_ms, 8000u);
  auto off = parse_config(with("boot_retry_ms", "boot_retry_ms = 0"), "gantryd.toml");
  ASSERT_TRUE(off.is_ok());
  EXPECT_EQ(off.value().config.boot_retry_ms, 0u);
  EXPECT_NE(error_of(with("boot_retry_max_ms", "boot_retry_max_ms = 100"))
                .find("canopen.boot_retry_max_ms: must be at least canopen.boot_retry_ms (500)"),
            std::string::npos);
  EXPECT_NE(error_of(with("boot_retry_ms", "boot_retry_ms = 60001")).find("canopen.boot_retry_ms"),
            std::string::npos);
}

TEST(Config, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of(with("bitrate", "bitrat = 500000"))
                .rfind("gantryd.toml:7: can.bitrat: unknown key", 0),
            0u);
  EXPECT_NE(error_of(with("bitrate", "bitrate = 2000000"))
                .find(":7: can.bitrate: must be from 10000 to 1000000"),
            std::string::npos);
  EXPECT_NE(error_of(with("period_us", "period_us = 1000.5"))
                .find("cycle.period_us: must be a whole number"),
            std::string::npos);
  EXPECT_NE(error_of(with("period_us", "period_us = 1234")).find("0x60C2"), std::string::npos);
  EXPECT_NE(
      error_of(with("base_id", "base_id = 0x600")).find("protocol.base_id: must be from 1664"),
      std::string::npos);
  EXPECT_NE(error_of(with("bus_jobs", "bus_jobs = 1")).find("must be true or false"),
            std::string::npos);
  EXPECT_NE(error_of(with("drive_consumer_ms", "drive_consumer_ms = 100"))
                .find("heartbeat.drive_consumer_ms"),
            std::string::npos);
  EXPECT_NE(
      error_of(with("node_id = 2", "node_id = 1")).find("axes.y.node_id: node 1 is already axis x"),
      std::string::npos);
  EXPECT_NE(error_of(with("node_id = 3", "node_id = 127")).find("master's node id"),
            std::string::npos);
  EXPECT_NE(error_of(with("sign = -1", "sign = 0")).find("axes.y.sign: must be 1 or -1"),
            std::string::npos);
  EXPECT_NE(error_of(with("max_mm = 300.0", "max_mm = -1")).find("axes.y.max_mm: must be greater"),
            std::string::npos);
  EXPECT_NE(error_of(with("velocity = 225        # mm/s", "velocity = [10, 20]"))
                .find("axes.x.velocity: [min, max] needs"),
            std::string::npos);
  EXPECT_NE(error_of(with("jerk = 2400           # mm/s^3", "jerk = -5")).find("axes.x.jerk"),
            std::string::npos);
  EXPECT_NE(error_of(with("[axes.z]", "[axes.w]")).find("axes.w: unknown key"), std::string::npos);
  EXPECT_NE(error_of(with("[supervision]", "[supervisor]")).find("supervisor: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(with("interface", "interface = \"can0")).find("gantryd.toml:6"),
            std::string::npos);
  EXPECT_NE(error_of(with("counts_per_mm = 2000.0", "counts_per_mm = 1e9")).find("32-bit"),
            std::string::npos);
}

TEST(Config, DrivesTablesGiveTheEdsAndTheVendorWrites) {
  const std::string text = example() +
                           "\n[drives.3]\neds = \"drives/z.eds\"\n"
                           "[[drives.3.sdo]]\nindex = 0x2000\nsubindex = 3\nvalue = -25\n"
                           "[[drives.3.sdo]]\nindex = 0x2001\nsubindex = 0\nvalue = 0xFFFF\n"
                           "size = 2\n"
                           "[drives.1]\neds = \"/opt/eds/x.eds\"\n";
  auto r = parse_config(text, "/etc/gantryd/gantryd.toml");
  ASSERT_TRUE(r) << r.error().message;
  const Config& c = r.value().config;
  ASSERT_EQ(c.drives.size(), 2u);
  ASSERT_NE(c.drive(3), nullptr);
  EXPECT_EQ(c.drive(3)->eds, "/etc/gantryd/drives/z.eds");  // relative to the file's folder
  EXPECT_EQ(c.drive(1)->eds, "/opt/eds/x.eds");
  EXPECT_EQ(c.drive(2), nullptr);
  ASSERT_EQ(c.drive(3)->sdo.size(), 2u);
  const VendorWriteConfig& a = c.drive(3)->sdo[0];
  EXPECT_EQ(a.index, 0x2000);
  EXPECT_EQ(a.subindex, 3);
  EXPECT_EQ(a.value, -25);
  EXPECT_EQ(a.size, 0);  // from the EDS
  EXPECT_EQ(c.drive(3)->sdo[1].size, 2);
  EXPECT_EQ(c.drive(3)->sdo[1].value, 0xFFFF);
}

// The homing keys of [axes.x] after its jerk line.
std::string with_homing(const std::string& keys) {
  return with("jerk = 2400           # mm/s^3", "jerk = 2400\n" + keys);
}

TEST(Config, HomingKeysBecomeTheDriveObjectsInCounts) {
  auto r = parse_config(with_homing("homing_method = 19\nhoming_speed_to_switch = 20\n"
                                    "homing_speed_to_zero = 2.5\nhoming_acceleration = 500\n"
                                    "home_offset_mm = -1.5\nhoming_timeout_s = 12\n"
                                    "require_homing = true"),
                        "gantryd.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const Config& c = r.value().config;
  const canopen::HomingSetup h = c.homing_setup(0);
  EXPECT_EQ(h.method, 19);
  EXPECT_EQ(h.speed_to_switch, 20'000u);  // 1000 counts/mm
  EXPECT_EQ(h.speed_to_zero, 2'500u);
  EXPECT_EQ(h.acceleration, 500'000u);
  EXPECT_EQ(h.home_offset, -1500);
  EXPECT_EQ(h.timeout_ns, 12'000'000'000);
  EXPECT_EQ(c.homing_required_mask(), 0x01);
  // Left out: method 35 (the current position), not required, speeds within the limits.
  const canopen::HomingSetup y = c.homing_setup(1);
  EXPECT_EQ(y.method, 35);
  EXPECT_FALSE(c.axes[1].homing.required);
  EXPECT_LE(c.axes[1].homing.speed_to_zero_mm_s, c.axes[1].homing.speed_to_switch_mm_s);
}

TEST(Config, HomingKeysAreChecked) {
  EXPECT_NE(error_of(with_homing("homing_method = 36"))
                .find("axes.x.homing_method: must be a CiA 402 homing method, 1..35 or 37"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_method = 0")).find("axes.x.homing_method: must be from 1"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_speed_to_switch = 300"))
                .find("axes.x.homing_speed_to_switch: must not exceed the axis's velocity limit "
                      "(225 mm/s)"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_speed_to_switch = 5\nhoming_speed_to_zero = 6"))
                .find("axes.x.homing_speed_to_zero: must not exceed homing_speed_to_switch (5"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_acceleration = 3000"))
                .find("axes.x.homing_acceleration: must not exceed the axis's acceleration limit "
                      "(2400 mm/s^2)"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_acceleration = 0")).find("must be positive"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_timeout_s = 0")).find("axes.x.homing_timeout_s"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("homing_timeout_s = 5000")).find("at most 3600 s"),
            std::string::npos);
  EXPECT_NE(error_of(with_homing("home_offset_mm = 1e7")).find("0x607C"), std::string::npos);
  EXPECT_NE(error_of(with_homing("require_homing = 1")).find("axes.x.require_homing: must be true"),
            std::string::npos);
}

TEST(BusLoad, WorstCaseFrameLengths) {
  EXPECT_EQ(worst_case_frame_bits(0), 55);   // SYNC
  EXPECT_EQ(worst_case_frame_bits(1), 65);   // heartbeat
  EXPECT_EQ(worst_case_frame_bits(6), 115);  // RPDO1 / TPDO1
  EXPECT_EQ(worst_case_frame_bits(8), 135);
  BusLoadInput in;  // 3 drives, 1 Mbit/s, 1 ms
  const BusLoad l = bus_load(in);
  EXPECT_NEAR(l.bits_per_cycle, 55 + 6 * 115 + 4 * 65 * 0.01, 1e-9);
  EXPECT_NEAR(l.load, 0.7476, 1e-4);
  in.cycle_period_us = 500;
  EXPECT_GT(bus_load(in).load, kBusLoadLimit);
}

TEST(BusLoad, RefusesACycleTheBusCannotCarry) {
  const std::string e = error_of(with("period_us", "period_us = 500"));
  EXPECT_NE(e.find("cycle.period_us: a cycle needs"), std::string::npos) << e;
  EXPECT_NE(e.find("cannot carry"), std::string::npos) << e;
  EXPECT_FALSE(error_of(with("bitrate", "bitrate = 250000")).empty());
}

TEST(Permissions, RefusesFilesOthersCanWrite) {
  EXPECT_TRUE(check_config_permissions(0100644, "/etc/gantryd/gantryd.toml"));
  EXPECT_TRUE(check_config_permissions(0100600, "/etc/gantryd/gantryd.toml"));
  EXPECT_TRUE(check_config_permissions(0100444, "/etc/gantryd/gantryd.toml"));
  auto e = check_config_permissions(0100664, "/etc/gantryd/gantryd.toml");
  ASSERT_FALSE(e);
  EXPECT_NE(e.message().find("mode 0664 lets the group write"), std::string::npos) << e.message();
  EXPECT_NE(e.message().find("chmod go-w"), std::string::npos);
  EXPECT_NE(check_config_permissions(0100646, "f").message().find("others"), std::string::npos);
  EXPECT_NE(check_config_permissions(0100666, "f").message().find("group and others"),
            std::string::npos);
}

// read_trusted_file on real files in a scratch folder: it reads what the checks allow, refuses
// everything else by the descriptor it opened, and never blocks.
class TrustedFile : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gantry-trusted-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string put(const std::string& name, const std::string& text, mode_t mode) {
    const std::string p = dir_ + "/" + name;
    std::ofstream(p) << text;
    ::chmod(p.c_str(), mode);
    return p;
  }
  std::string dir_;
};

TEST_F(TrustedFile, ReadsARegularFileOfItsOwnUserOrRoot) {
  const auto p = put("a.toml", "x = 1\n", 0640);
  auto r = read_trusted_file(p, "the configuration");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  EXPECT_EQ(r.value(), "x = 1\n");
}

TEST_F(TrustedFile, RefusesASymbolicLinkEvenToAGoodFile) {
  const auto p = put("a.toml", "x = 1\n", 0640);
  std::filesystem::create_symlink(p, dir_ + "/link.toml");
  auto r = read_trusted_file(dir_ + "/link.toml", "the configuration");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.error().message, dir_ + "/link.toml: is a symbolic link (to " + p +
                                   "); gantryd reads the configuration only from the file "
                                   "itself: give its real path");
}

TEST_F(TrustedFile, RefusesWhatIsNoRegularFileWithoutBlocking) {
  ASSERT_EQ(::mkfifo((dir_ + "/fifo").c_str(), 0600), 0);  // open() would wait for a writer
  auto r = read_trusted_file(dir_ + "/fifo", "the job file");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.error().message, dir_ + "/fifo: is not a regular file");
  r = read_trusted_file(dir_, "the job file");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.error().message, dir_ + ": is not a regular file");
  r = read_trusted_file(dir_ + "/none", "the job file");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.error().message,
            dir_ + "/none: cannot open the job file (No such file or directory)");
}

TEST_F(TrustedFile, RefusesAFileTheGroupCanWrite) {
  const auto p = put("a.toml", "x = 1\n", 0660);
  auto r = read_trusted_file(p, "the job file");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.error().message, p +
                                   ": mode 0660 lets the group write the job file; refusing it "
                                   "(fix with: chmod go-w " +
                                   p + ")");
}

TEST_F(TrustedFile, RefusesAFileOfAnotherUser) {
  // The decision from what fstat says, for any user running the test ...
  EXPECT_TRUE(check_trusted_file({0100640, 0}, "f", 998, "the configuration"));
  EXPECT_TRUE(check_trusted_file({0100640, 998}, "f", 998, "the configuration"));
  auto m = check_trusted_file({0100640, 4242}, "f", 998, "the configuration");
  ASSERT_FALSE(m);
  EXPECT_NE(
      m.message().find("f: owned by uid 4242, not by root or the user gantryd runs as (uid 998"),
      std::string::npos)
      << m.message();
  // ... and on a real file, where the test may give one away (root; CI runs as root).
  if (::geteuid() != 0) GTEST_SKIP() << "chown to another user needs root";
  const auto p = put("a.toml", "x = 1\n", 0644);
  ASSERT_EQ(::chown(p.c_str(), 65534, 65534), 0);
  auto r = read_trusted_file(p, "the configuration");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.error().message.rfind(p + ": owned by uid 65534", 0), 0u) << r.error().message;
}

}  // namespace
}  // namespace gantry::daemon::config
