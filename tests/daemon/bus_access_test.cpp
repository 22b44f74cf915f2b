// What the bus may do: [access] bus_commands and [protocol] bus_jobs, applied to frames from
// the bus and not to the local control socket; STOP and STATUS_REQUEST always pass.

#include "gantry/protocol/bus_access.hpp"

#include <gtest/gtest.h>

#include "gantry/can/frame_text.hpp"
#include "gantry/config/config.hpp"
#include "gantry/motion/axis_group.hpp"
#include "session_machine.hpp"

namespace gantry::daemon {
namespace {

using motion::Origin;
using protocol::ProtocolError;

can::Frame frame(const char* text) { return *can::parse_cansend(text); }

std::optional<protocol::Rejected> rejected(const motion::Output& out) {
  for (const auto& f : out.frames) {
    auto r = protocol::decode_reply(f);
    if (r && std::holds_alternative<protocol::Rejected>(*r))
      return std::get<protocol::Rejected>(*r);
  }
  return std::nullopt;
}

motion::AxisGroupSettings settings(protocol::BusAccess access) {
  motion::AxisGroupSettings s;
  s.assembler.machine = test::example_machine();
  s.bus_access = access;
  return s;
}

TEST(BusAccess, BusJobsFalseTurnsOffJobsStartPowerAndResetFromTheBus) {
  protocol::BusAccess a;
  a.jobs = false;
  motion::AxisGroup g(settings(a));
  // Each refused with bus_jobs_disabled; nothing changes (today POWER, START and RESET passed).
  for (const char* f : {"680#01.07.03.00.0400.0100", "680#10.07.0000.00000000",
                        "680#40.07.0400.EB07", "680#41.07", "680#44", "680#46.01"}) {
    const auto out = g.on_frame(frame(f));
    const auto r = rejected(out);
    ASSERT_TRUE(r) << f;
    EXPECT_EQ(r->code, ProtocolError::kBusJobsDisabled) << f;
    EXPECT_EQ(r->field, 0) << f;
    EXPECT_TRUE(out.actions.empty()) << f;
  }
  EXPECT_EQ(g.state(), motion::State::kDisabled);
  // STOP, ABORT and STATUS_REQUEST still pass (STOP is refused by the state, not by access).
  EXPECT_EQ(rejected(g.on_frame(frame("680#42.00")))->code, ProtocolError::kWrongState);
  EXPECT_FALSE(rejected(g.on_frame(frame("680#43.00"))));
  EXPECT_FALSE(rejected(g.on_frame(frame("680#45"))));
  // The local control socket may do everything.
  const auto on = g.on_frame(frame("680#46.01"), Origin::kLocal);
  EXPECT_FALSE(rejected(on));
  ASSERT_EQ(on.actions.size(), 1u);
  EXPECT_EQ(on.actions[0].kind, motion::ActionKind::kEnableDrives);
}

TEST(BusAccess, TheAllowListRefusesWhatItLeavesOut) {
  protocol::BusAccess a;
  a.listed.fill(false);  // bus_commands = []
  motion::AxisGroup g(settings(a));
  for (const char* f :
       {"680#01.07.03.00.0400.0100", "680#41.07", "680#43.00", "680#44", "680#46.01"}) {
    const auto r = rejected(g.on_frame(frame(f)));
    ASSERT_TRUE(r) << f;
    EXPECT_EQ(r->code, ProtocolError::kNotAllowed) << f;
    EXPECT_EQ(g.status().last_error, ProtocolError::kNotAllowed);
  }
  // STOP and STATUS_REQUEST are always taken: stopping must work from anywhere.
  EXPECT_NE(rejected(g.on_frame(frame("680#42.00")))->code, ProtocolError::kNotAllowed);
  const auto status = g.on_frame(frame("680#45"));
  ASSERT_EQ(status.frames.size(), 1u);
  EXPECT_TRUE(
      std::holds_alternative<protocol::StatusReply>(*protocol::decode_reply(status.frames[0])));
  // A job sent through the control socket is assembled as from the bus.
  EXPECT_FALSE(rejected(g.on_frame(frame("680#46.01"), Origin::kLocal)));
  EXPECT_FALSE(rejected(g.on_frame(frame("680#01.07.03.00.0400.0100"), Origin::kLocal)));
  EXPECT_TRUE(g.assembler().open());
}

TEST(BusAccess, TheConfigurationNamesTheCommands) {
  std::string text = R"([access]
bus_commands = ["status", "stop", "abort"]
control_socket = "/run/gantryd/control"
[axes.x]
node_id = 1
counts_per_mm = 1000.0
min_mm = 0.0
max_mm = 400.0
velocity = 225
acceleration = 2400
jerk = 2400
[axes.y]
node_id = 2
counts_per_mm = 1000.0
min_mm = 0.0
max_mm = 300.0
velocity = 225
acceleration = 2400
jerk = 2400
[axes.z]
node_id = 3
counts_per_mm = 1000.0
min_mm = 0.0
max_mm = 100.0
velocity = 225
acceleration = 2400
jerk = 2400
)";
  auto r = config::parse_config(text, "g.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const auto& c = r.value().config;
  EXPECT_EQ(c.control_socket, "/run/gantryd/control");
  EXPECT_EQ(c.control_group, "gantryd");
  const auto s = config::axis_group_settings(c);
  using B = protocol::BusCommand;
  EXPECT_TRUE(s.bus_access.allows(B::kAbort));
  EXPECT_FALSE(s.bus_access.allows(B::kJob));
  EXPECT_FALSE(s.bus_access.allows(B::kPower));
  auto bad = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    auto e = config::parse_config(t, "g.toml");
    EXPECT_FALSE(e.is_ok()) << to;
    return e.is_ok() ? std::string() : e.error().message;
  };
  const std::string list = R"(bus_commands = ["status", "stop", "abort"])";
  EXPECT_EQ(bad(list, R"(bus_commands = ["status", "jog"])"),
            "g.toml:2: access.bus_commands: unknown command \"jog\" (job, start, stop, abort, "
            "reset, status, power)");
  EXPECT_EQ(bad(list, R"(bus_commands = ["stop", "stop"])"),
            "g.toml:2: access.bus_commands: \"stop\" is listed twice");
  EXPECT_EQ(bad(list, R"(bus_commands = "stop")"),
            "g.toml:2: access.bus_commands: must be a list of command names");
  EXPECT_EQ(bad(R"(control_socket = "/run/gantryd/control")", R"(control_socket = "control")"),
            "g.toml:3: access.control_socket: must be an absolute path of at most 107 characters, "
            "or \"\" for none");
}

}  // namespace
}  // namespace gantry::daemon
