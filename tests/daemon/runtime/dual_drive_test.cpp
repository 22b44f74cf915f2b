// A dual-drive (gantry) axis on the whole stack in one process: examples/gantry-dual-x.toml, x
// carried by nodes 1 and 4 (node 4 mirrored, sign -1, 5000 counts of offset), four simulated
// drives. Both drives of x follow the same setpoint, each in its own counts; a slipping end is a
// FAULT skew naming both nodes, and both drives stop (docs/faults.md).

#include <gtest/gtest.h>

#include <optional>

#include "../../support/setpoint_checks.hpp"
#include "gantry_harness.hpp"

namespace gantry::runtime {
namespace {

cfg::Config dual_x(double skew_window_mm = 0.3, const std::string& x_keys = "") {
  std::string text = read(std::string(GANTRY_SOURCE_DIR) + "/examples/gantry-dual-x.toml");
  const std::string key = "skew_window_mm = 0.3";
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, key.size(),
               "skew_window_mm = " + std::to_string(skew_window_mm) + "\n" + x_keys);
  auto c = cfg::parse_config(text, std::string(GANTRY_SOURCE_DIR) + "/examples/gantry-dual-x.toml");
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value().config;
}

// The drives of the trace: x's first (0) and second (3), y (1), z (2).
std::vector<test::TracedDrive> traced(const cfg::Config& c) {
  std::vector<test::TracedDrive> v;
  const auto drives = c.bus_drives();
  for (std::size_t d = 0; d < drives.size(); ++d) {
    v.push_back({static_cast<int>(d), drives[d].axis, drives[d].scale});
  }
  return v;
}

std::size_t followed_by_both(const std::vector<SentSetpoint>& trace) {
  std::size_t n = 0;
  for (const auto& e : trace) n += e.followed[0] && e.followed[3] && e.moving;
  return n;
}

TEST(DualDrive, TheExampleConfiguresXOnNodes1And4EachWithItsOwnScale) {
  const cfg::Config c = dual_x();
  const auto drives = c.bus_drives();
  ASSERT_EQ(drives.size(), 4u);
  EXPECT_EQ(drives[0].node_id, 1);
  EXPECT_EQ(drives[3].node_id, 4);
  EXPECT_EQ(drives[3].axis, 0);
  EXPECT_TRUE(drives[3].second);
  EXPECT_EQ(drives[3].scale.sign, -1);
  EXPECT_EQ(drives[3].scale.offset_counts, 5000);
  EXPECT_EQ(c.axes[0].skew_window_mm, 0.3);
}

TEST(DualDrive, BothDrivesOfXFollowTheSameSetpointEachInItsOwnCounts) {
  const cfg::Config c = dual_x();
  {
    Gantry g(c);
    g.start_moving();
    ASSERT_TRUE(g.run_until([&] { return !g.replies_of<proto::Done>().empty(); }, 15.0))
        << "the job did not end";
    const auto dones = g.replies_of<proto::Done>();
    EXPECT_EQ(dones[0].outcome, proto::Outcome::kCompleted);
    EXPECT_TRUE(g.replies_of<proto::Fault>().empty());
    g.run_for(0.1);
    g.drain();
    const auto& trace = g.trace();
    // The whole job (about 5 s at 1 ms) moved both drives of x.
    EXPECT_GT(followed_by_both(trace), 4000u);
    // Every drive's every followed target is its axis's setpoint in its own counts, and the
    // setpoints keep p, v, a, j (the harness checks those when it ends).
    for (const auto& d : traced(c)) {
      EXPECT_EQ(test::check_drive_targets(trace, g.sys().period_s(), c.machine().limits, d), "")
          << "drive " << d.drive;
    }
    // Node 4 is node 1 mirrored about 5000 counts: the same millimetres, other counts.
    double max_skew_mm = 0.0, max_x = 0.0;
    for (const auto& e : trace) {
      if (!(e.followed[0] && e.followed[3])) continue;
      EXPECT_EQ(e.targets[3], 5000 - e.targets[0]);
      max_x = std::max(max_x, std::abs(e.setpoint.position[0]));
      if (e.actual_valid[0] && e.actual_valid[3] && e.actual_age[0] == e.actual_age[3]) {
        max_skew_mm = std::max(max_skew_mm, std::abs(c.axes[0].scale.to_mm(e.actual[0]) -
                                                     c.axes[0].second_scale.to_mm(e.actual[3])));
      }
    }
    EXPECT_GT(max_x, 100.0) << "x hardly moved";
    EXPECT_LT(max_skew_mm, 0.05) << "two equal drives on one setpoint stay square";
    // What the simulated drives were sent, in their own counts: node 4's record mirrors node 1's.
    std::lock_guard lock(g.sim().mutex());
    const auto& n1 = g.sim().network().find(1)->record().samples();
    const auto& n4 = g.sim().network().find(4)->record().samples();
    ASSERT_GT(n1.size(), 4000u);
    ASSERT_GT(n4.size(), 4000u);
    std::int32_t max1 = n1[0].target, min4 = n4[0].target;
    for (const auto& s : n1) max1 = std::max(max1, s.target);
    for (const auto& s : n4) min4 = std::min(min4, s.target);
    EXPECT_EQ(min4, 5000 - max1) << "node 4's farthest target is node 1's, mirrored";
  }
}

TEST(DualDrive, ASlippingDriveIsASkewFaultNamingBothNodesAndBothStop) {
  const cfg::Config c = dual_x(0.5);
  Gantry g(c);
  g.start_moving();
  const std::size_t from1 = g.record_size(0), from4 = g.record_size(3);
  // Node 4's end of the beam slips at 5 mm/s: 0.5 mm apart after about 0.1 s.
  g.sim().with_drives([](sim::Network& n, can::FrameSink&) { n.find(4)->set_slip(5.0); });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  g.run_for(0.05);
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].job, 1);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kSkew);
  EXPECT_EQ(faults[0].axis, 0) << "x";
  EXPECT_EQ(faults[0].detail >> 24, 1u) << "the first drive's node";
  EXPECT_EQ((faults[0].detail >> 16) & 0xFF, 4u) << "the second drive's node";
  const std::uint32_t um = faults[0].detail & 0xFFFF;
  EXPECT_GE(um, 500u) << "beyond the 0.5 mm window (in whole um, rounded down)";
  EXPECT_LT(um, 700u) << "caught within a few cycles of crossing it";
  EXPECT_EQ(g.sys().shared().fault_node.load(), 1u);
  const auto dones = g.replies_of<proto::Done>();
  ASSERT_EQ(dones.size(), 1u);
  EXPECT_EQ(dones[0].outcome, proto::Outcome::kFaulted);
  // Both drives of x (and y, z) come to rest on the controlled stop, never a jump.
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0)) << "moving";
  g.sim().with_drives([](sim::Network& n, can::FrameSink&) { n.find(4)->set_slip(0.0); });
  g.run_for(0.2);
  for (const auto& [d, from] : {std::pair<int, std::size_t>{0, from1}, {3, from4}}) {
    const auto [step, rest] = g.targets_after(d, from);
    EXPECT_LE(step, 0.225 * 1.01 + 0.001) << "drive " << d << " target jumped";
    EXPECT_TRUE(rest) << "drive " << d << " not at rest";
  }
  g.drain();
  for (const auto& d : traced(c)) {
    EXPECT_EQ(test::check_drive_targets(g.trace(), g.sys().period_s(), c.machine().limits, d), "")
        << "drive " << d.drive;
  }
}

// HOME of a dual-drive x homes both drives, each on its own (method 35: where it stands, which
// then reads as the home offset); x is homed once both are, both read the same millimetres, and
// a job after it moves both without a step.
TEST(DualDrive, HomeHomesBothDrivesOfXAndAJobFollowsWithoutAStep) {
  const cfg::Config c =
      dual_x(0.3, "homing_method = 35\nhome_offset_mm = 5\nhoming_timeout_s = 5\n");
  Gantry g(c);
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  g.sys().controller().command(proto::Home{0});
  auto homing_done = [&]() -> std::optional<proto::Done> {
    for (const auto& d : g.replies_of<proto::Done>()) {
      if (d.job == 0) return d;
    }
    return std::nullopt;
  };
  ASSERT_TRUE(g.run_until([&] { return homing_done().has_value(); }, 10.0)) << "HOME never ended";
  EXPECT_EQ(homing_done()->outcome, proto::Outcome::kCompleted);
  EXPECT_EQ(homing_done()->home_axis, 0);
  EXPECT_EQ(g.sys().shared().homed.load() & 1u, 1u) << "x homed: both its drives";
  g.run_for(0.05);
  {
    std::lock_guard lock(g.sim().mutex());
    const auto n1 = g.sim().network().find(1)->dictionary().get(canopen::od::kPositionActual, 0);
    const auto n4 = g.sim().network().find(4)->dictionary().get(canopen::od::kPositionActual, 0);
    EXPECT_NEAR(c.axes[0].scale.to_mm(static_cast<std::int32_t>(n1)), 5.0, 0.01);
    EXPECT_NEAR(c.axes[0].second_scale.to_mm(static_cast<std::int32_t>(n4)), 5.0, 0.01);
  }
  const std::size_t from1 = g.record_size(0), from4 = g.record_size(3);
  g.submit_short_move(3);
  ASSERT_TRUE(g.run_until(
      [&] {
        for (const auto& d : g.replies_of<proto::Done>()) {
          if (d.job == 3) return true;
        }
        return false;
      },
      15.0));
  EXPECT_EQ(g.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
  EXPECT_TRUE(g.replies_of<proto::Fault>().empty());
  g.run_for(0.2);  // held at the end
  for (const auto& [d, from] : {std::pair<int, std::size_t>{0, from1}, {3, from4}}) {
    const auto [step, rest] = g.targets_after(d, from);
    EXPECT_LE(step, 0.225 * 1.01 + 0.001) << "drive " << d << " target jumped";
    EXPECT_TRUE(rest) << "drive " << d << " not at rest";
  }
  g.drain();
  for (const auto& d : traced(c)) {
    EXPECT_EQ(test::check_drive_targets(g.trace(), g.sys().period_s(), c.machine().limits, d), "")
        << "drive " << d.drive;
  }
}

}  // namespace
}  // namespace gantry::runtime
