// The whole stack with simulated drives that come up late, never, or vanish and return
// (docs/operations.md, "Drives that come up late"): gantryd stays up, says which drive it waits
// for (STATUS WaitingForDrives, byte 3), refuses POWER (drives_missing) until every drive is
// configured, boots a drive when it appears, and then runs a job. Real time, a few seconds each;
// the 30 s case runs in virtual time in tests/drivers/canopen/late_drive_test.cpp.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "gantry_harness.hpp"

namespace gantry::runtime {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// The demo configuration, boot retried after 200 ms, then at most every 1 s.
cfg::Config late_config() {
  cfg::Config c = config_with({});
  c.boot_retry_ms = 200;
  c.boot_retry_max_ms = 1000;
  return c;
}

std::function<void(std::vector<sim::DriveConfig>&)> power(std::uint8_t node, std::int64_t on_ns) {
  return [node, on_ns](std::vector<sim::DriveConfig>& drives) {
    for (auto& d : drives) {
      if (d.node_id == node) d.power_on_ns = on_ns;
    }
  };
}

// The STATUS the daemon answers now. The periodic STATUS of a controller pass that began before
// the request may arrive first, with the state of before; the second STATUS after the request is
// the answer or a later periodic one, both built after the request was read.
proto::StatusReply status(Gantry& g) {
  const std::size_t before = g.replies_of<proto::StatusReply>().size();
  g.sys().controller().command(proto::StatusRequest{});
  EXPECT_TRUE(
      g.run_until([&] { return g.replies_of<proto::StatusReply>().size() > before + 1; }, 1.0));
  return g.replies_of<proto::StatusReply>().back();
}

// The first ACK or NAK among the replies from index `from` on: the answer to a command. The
// periodic STATUS (every 250 ms) may come between the command and its answer, so the first reply
// after the command is not necessarily the answer.
const proto::Reply* answer_from(const Gantry& g, std::size_t from) {
  for (std::size_t i = from; i < g.replies().size(); ++i) {
    const proto::Reply& r = g.replies()[i];
    if (std::holds_alternative<proto::Accepted>(r) || std::holds_alternative<proto::Rejected>(r)) {
      return &r;
    }
  }
  return nullptr;
}

// POWER on from the bus: the answer it got.
proto::Reply power_on(Gantry& g) {
  const std::size_t before = g.replies().size();
  g.sys().controller().command(proto::Power{true});
  EXPECT_TRUE(g.run_until([&] { return answer_from(g, before) != nullptr; }, 1.0));
  const proto::Reply* r = answer_from(g, before);
  return r ? *r : proto::Reply{proto::StatusReply{}};
}

void expect_refused_for(const proto::Reply& r, std::uint16_t mask) {
  const auto* no = std::get_if<proto::Rejected>(&r);
  ASSERT_NE(no, nullptr) << "POWER was not refused";
  EXPECT_EQ(no->code, proto::ProtocolError::kDrivesMissing);
  EXPECT_EQ(no->index, mask);
}

// What the daemon says and holds when it did not get ready: its state, what the RT thread
// publishes, every FAULT and every refusal it sent.
std::string describe(Gantry& g) {
  std::ostringstream o;
  const auto& sh = g.sys().shared();
  o << "state " << static_cast<int>(g.state()) << ", enabled " << sh.enabled.load() << ", fault "
    << sh.fault.load() << " (node " << sh.fault_node.load() << "), drives_missing "
    << sh.drives_missing.load() << ", booted " << sh.booted.load();
  for (const auto& f : g.replies_of<proto::Fault>()) {
    o << "; FAULT code " << static_cast<int>(f.code) << " axis " << static_cast<int>(f.axis)
      << " detail " << f.detail;
  }
  for (const auto& r : g.replies_of<proto::Rejected>()) {
    o << "; NAK code " << static_cast<int>(r.code) << " index " << r.index;
  }
  return o.str();
}

void expect_job_completes(Gantry& g, std::uint8_t id) {
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0))
      << "not ready: " << describe(g);
  g.submit_short_move(id);
  ASSERT_TRUE(g.run_until(
      [&] {
        for (const auto& d : g.replies_of<proto::Done>()) {
          if (d.job == id) return true;
        }
        return false;
      },
      10.0));
  const auto dones = g.replies_of<proto::Done>();
  EXPECT_EQ(dones.back().outcome, proto::Outcome::kCompleted);
}

TEST(LateDrives, ADriveThatComesUpLateIsWaitedForThenBootedAndAJobRuns) {
  Gantry g(late_config(), {}, nullptr, power(3, 1500 * kMs));
  ASSERT_TRUE(g.run_until([&] { return g.sys().master().configured(0); }, 1.0));
  EXPECT_EQ(g.sys().shared().drives_missing.load(), 0b100u);
  const auto st = status(g);
  EXPECT_EQ(st.state, proto::StateCode::kWaitingForDrives);
  EXPECT_EQ(st.queued, 0b100);
  expect_refused_for(power_on(g), 0b100);
  EXPECT_FALSE(g.sys().shared().boot_failed.load());

  // Powered at 1.5 s: booted on its boot-up, then the demo's power on at start enables all.
  ASSERT_TRUE(g.run_until([&] { return g.sys().shared().drives_missing.load() == 0; }, 3.0));
  expect_job_completes(g, 1);
  EXPECT_TRUE(g.replies_of<proto::Fault>().empty());
}

TEST(LateDrives, ADriveThatNeverAppearsIsReportedAndPowerIsRefused) {
  Gantry g(late_config(), {}, nullptr, power(1, -1));
  g.expect_cycles = false;  // the SYNC waits for every drive
  g.run_for(2.0);
  EXPECT_EQ(g.sys().shared().drives_missing.load(), 0b001u);
  EXPECT_FALSE(g.sys().shared().boot_failed.load());
  EXPECT_FALSE(g.sys().shared().fault.load()) << "a drive that is not there is no fault";
  EXPECT_EQ(g.state(), motion::State::kDisabled);
  const auto st = status(g);
  EXPECT_EQ(st.state, proto::StateCode::kWaitingForDrives);
  EXPECT_EQ(st.queued, 0b001);
  expect_refused_for(power_on(g), 0b001);
  EXPECT_TRUE(g.sys().master().configured(1));
  EXPECT_TRUE(g.sys().master().configured(2));
  EXPECT_TRUE(g.sys().master().status(0).missing);
  EXPECT_TRUE(g.replies_of<proto::Fault>().empty());
}

TEST(LateDrives, ADriveThatVanishesWithPowerOffIsMissingWithoutAFaultAndBootedWhenItReturns) {
  Gantry g(late_config());
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 5.0));
  g.sys().controller().command(proto::Power{false});
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().enabled.load(); }, 2.0));
  g.run_for(0.1);  // the drives report switch on disabled

  g.sim().with_drives([](sim::Network& n, can::FrameSink&) { n.find(2)->power_off(); });
  ASSERT_TRUE(g.run_until([&] { return g.sys().shared().drives_missing.load() == 0b010; }, 2.0));
  EXPECT_FALSE(g.sys().shared().fault.load()) << "with the drives off, a lost drive is missing";
  EXPECT_TRUE(g.replies_of<proto::Fault>().empty());
  EXPECT_EQ(status(g).state, proto::StateCode::kWaitingForDrives);
  expect_refused_for(power_on(g), 0b010);

  g.sim().with_drives(
      [](sim::Network& n, can::FrameSink& out) { n.find(2)->power_on(monotonic_now_ns(), out); });
  ASSERT_TRUE(g.run_until([&] { return g.sys().shared().drives_missing.load() == 0; }, 2.0));
  const auto ok = power_on(g);
  EXPECT_TRUE(std::holds_alternative<proto::Accepted>(ok));
  expect_job_completes(g, 2);
  EXPECT_TRUE(g.replies_of<proto::Fault>().empty());
}

TEST(LateDrives, ADriveThatVanishesMidJobFaultsAndAfterItReturnsResetAndPowerWork) {
  Gantry g(late_config());
  g.start_moving();
  g.sim().with_drives([](sim::Network& n, can::FrameSink&) { n.find(3)->power_off(); });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  ASSERT_FALSE(g.replies_of<proto::Fault>().empty());
  EXPECT_EQ(g.sys().shared().fault_node.load(), 3u);
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
  ASSERT_TRUE(
      g.run_until([&] { return (g.sys().shared().drives_missing.load() & 0b100) != 0; }, 2.0));

  g.sim().with_drives(
      [](sim::Network& n, can::FrameSink& out) { n.find(3)->power_on(monotonic_now_ns(), out); });
  ASSERT_TRUE(g.run_until([&] { return g.sys().shared().drives_missing.load() == 0; }, 2.0));
  // RESET: the fault cleared, the power requested before is on again.
  const std::size_t before = g.replies().size();
  g.sys().controller().command(proto::Reset{});
  ASSERT_TRUE(g.run_until([&] { return answer_from(g, before) != nullptr; }, 2.0)) << describe(g);
  EXPECT_TRUE(std::holds_alternative<proto::Accepted>(*answer_from(g, before))) << describe(g);
  expect_job_completes(g, 3);
}

}  // namespace
}  // namespace gantry::runtime
