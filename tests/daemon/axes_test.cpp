// Machines with 1 to 6 axes: the configuration names and orders them, the job protocol carries a
// via point in one POINT frame per axis (0x10 + axis, up to 0x15), LIMIT / CYCLE_JERK / HOME
// take axis bytes up to the machine's count, and a 3-axis machine refuses the frames of axes it
// does not have exactly as it always did.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "../support/machine_axes.hpp"
#include "gantry/can/frame_text.hpp"
#include "gantry/config/config.hpp"
#include "gantry/job_file.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/job_assembler.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "session_machine.hpp"

namespace gantry::daemon {
namespace {

using namespace protocol;

can::Frame frame(const char* text) {
  auto f = can::parse_cansend(text);
  EXPECT_TRUE(f.has_value()) << text;
  return f.value_or(can::Frame{});
}

config::Config parsed(const std::string& text) {
  auto r = config::parse_config(text, "axes.toml");
  EXPECT_TRUE(r.is_ok()) << (r.is_ok() ? "" : r.error().message);
  return r.is_ok() ? r.value().config : config::Config{};
}

std::string error_of(const std::string& text) {
  auto r = config::parse_config(text, "axes.toml");
  EXPECT_FALSE(r.is_ok());
  return r.is_ok() ? "" : r.error().message;
}

// A machine of `n` axes: workspace [-10, 300] mm, the demo's limits.
MachineEnvelope machine(int n) {
  MachineEnvelope m;
  m.workspace_min.assign(n, -10.0);
  m.workspace_max.assign(n, 300.0);
  m.limits = Limits::symmetric(n, 225.0, 2400.0, 2400.0);
  return m;
}

TEST(Axes, OneToSixAxesAreConfiguredInTheOrderXYZABC) {
  for (const std::vector<std::string>& names : std::vector<std::vector<std::string>>{
           {"x"}, {"x", "y"}, {"x", "y", "z", "c"}, {"x", "y", "z", "a", "b", "c"}}) {
    const config::Config c = parsed(gantry::test::demo_config_with_axes(names));
    ASSERT_EQ(c.axes.size(), names.size());
    for (std::size_t a = 0; a < names.size(); ++a) {
      EXPECT_EQ(c.axes[a].name, names[a]);
      EXPECT_EQ(c.axes[a].node_id, a + 1);
    }
    EXPECT_EQ(c.machine().axes(), static_cast<int>(names.size()));
    EXPECT_EQ(config::axis_group_settings(c).assembler.machine.axes(),
              static_cast<int>(names.size()));
  }
  // The tables' order in the file does not matter: c after z, whatever comes first.
  const config::Config c = parsed(gantry::test::demo_config_with_axes({"c", "z", "y", "x"}));
  ASSERT_EQ(c.axes.size(), 4u);
  EXPECT_EQ(c.axes[0].name, "x");
  EXPECT_EQ(c.axes[0].node_id, 4);
  EXPECT_EQ(c.axes[3].name, "c");
  EXPECT_EQ(c.axes[3].node_id, 1);
}

std::string read(const std::string& path) {
  std::ifstream in(std::string(GANTRY_SOURCE_DIR) + "/" + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Axes, TheXYTableExampleTakesItsTwoColumnJobAndRefusesAThreeColumnOne) {
  const config::Config c = parsed(read("examples/xy-table.toml"));
  ASSERT_EQ(c.axes.size(), 2u);
  EXPECT_EQ(c.axes[1].scale.sign, -1);
  auto xy = parse_job_file(read("examples/xy-job.toml"), "xy-job.toml");
  ASSERT_TRUE(xy) << xy.error().message;
  EXPECT_FALSE(check_job(xy.value(), c.machine()));
  auto xyz = parse_job_file(read("examples/pick-and-place.toml"), "pick-and-place.toml");
  ASSERT_TRUE(xyz);
  const auto v = check_job(xyz.value(), c.machine());
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kWrongAxisCount);
}

TEST(Axes, TheConfigurationRefusesWhatIsNoMachine) {
  EXPECT_NE(error_of(gantry::test::demo_config_with_axes({"x", "y", "w"}))
                .find("axes.w: unknown key (expected one of: a, b, c, x, y, z)"),
            std::string::npos);
  EXPECT_NE(error_of(gantry::test::demo_config_with_axes({}, "[axes]\n"))
                .find("axes: no axis: give 1 to 6 tables [axes.<name>]"),
            std::string::npos);
  EXPECT_NE(error_of(gantry::test::demo_config_with_axes({})).find("axes: missing (1 to 6 tables"),
            std::string::npos);
  // A node is one axis's: x on node 1 and b on node 1 again.
  const std::string twice =
      gantry::test::demo_config_with_axes({"x"}) + gantry::test::demo_axis_table("b", 1);
  EXPECT_NE(error_of(twice).find("axes.b.node_id: node 1 is already axis x"), std::string::npos);
}

TEST(Axes, EveryDriveCountsInTheBusLoad) {
  // On 1 Mbit/s a 1 ms cycle carries the PDOs of four drives (at 99 %), not of five; six need
  // 2 ms.
  auto at = [](std::string text, const char* period) {
    const auto p = text.find("period_us = ");
    text.replace(p, text.find('\n', p) - p, std::string("period_us = ") + period);
    return text;
  };
  const std::string three = gantry::test::demo_config_with_axes({"x", "y", "z"});
  const std::string five = gantry::test::demo_config_with_axes({"x", "y", "z", "a", "b"});
  const std::string six = gantry::test::demo_config_with_axes({"x", "y", "z", "a", "b", "c"});
  EXPECT_TRUE(config::parse_config(at(three, "1000"), "axes.toml").is_ok());
  EXPECT_NE(error_of(at(five, "1000")).find("the bus cannot carry it"), std::string::npos);
  EXPECT_NE(error_of(at(six, "1000")).find("the bus cannot carry it"), std::string::npos);
  // 72 %: above the 70 % warning on a real bus, no warning on the in-process one (no wire).
  auto quiet = config::parse_config(at(six, "2000"), "axes.toml");
  ASSERT_TRUE(quiet.is_ok());
  EXPECT_EQ(quiet.value().warnings.size(), 0u);
  std::string on_can = at(six, "2000");
  const std::string inprocess = "interface = \"inprocess\"";
  on_can.replace(on_can.find(inprocess), inprocess.size(), "interface = \"can0\"");
  auto loaded = config::parse_config(on_can, "axes.toml");
  ASSERT_TRUE(loaded.is_ok());
  ASSERT_EQ(loaded.value().warnings.size(), 1u);
  EXPECT_NE(loaded.value().warnings[0].find("72 % load"), std::string::npos)
      << loaded.value().warnings[0];
}

TEST(Axes, TheDecoderTakesTheFramesOfTheMachinesAxes) {
  EXPECT_EQ(std::get<Point>(std::get<Command>(decode_command(frame("680#13.07.0200.E8030000"), 4))),
            (Point{7, 3, 2, 1000}));
  EXPECT_EQ(std::get<Point>(std::get<Command>(decode_command(frame("680#15.07.0000.18FCFFFF"), 6))),
            (Point{7, 5, 0, -1000}));
  EXPECT_EQ(
      std::get<Limit>(std::get<Command>(decode_command(frame("680#20.07.05.02.10270000"), 6))).axis,
      5);
  EXPECT_EQ(std::get<Home>(std::get<Command>(decode_command(frame("680#52.05"), 6))).axis, 5);
  // POINT of an axis the machine lacks: the unknown command a 3-axis gantry always answered.
  for (const char* t : {"680#13.07.0000.00000000", "680#15.07.0000.00000000"}) {
    const Rejection three = std::get<Rejection>(decode_command(frame(t)));
    EXPECT_EQ(three, (Rejection{0, frame(t).data[0], ProtocolError::kUnknownCommand, 0, 0}));
  }
  EXPECT_EQ(std::get<Rejection>(decode_command(frame("680#14.07.0000.00000000"), 4)),
            (Rejection{0, 0x14, ProtocolError::kUnknownCommand, 0, 0}));
  EXPECT_EQ(std::get<Rejection>(decode_command(frame("680#20.07.04.02.10270000"), 4)),
            (Rejection{7, 0x20, ProtocolError::kOutOfRange, 2, 4}));
  EXPECT_EQ(std::get<Rejection>(decode_command(frame("680#30.07.01.00.B0FFFFFF"), 1)),
            (Rejection{7, 0x30, ProtocolError::kOutOfRange, 2, 1}));
  EXPECT_EQ(std::get<Rejection>(decode_command(frame("680#52.02"), 2)),
            (Rejection{0, 0x52, ProtocolError::kOutOfRange, 1, 2}));
  EXPECT_TRUE(std::holds_alternative<Command>(decode_command(frame("680#52.FF"), 1)));
}

// A 6-axis job through the encoder, the decoder and the assembler: every coordinate arrives,
// the checksum is the sum of every frame, and a via point needs all six POINT frames.
TEST(Axes, ASixAxisJobRoundTripsAndItsChecksumCoversEveryFrame) {
  Job job;
  job.request.method = Method::k445;
  job.request.via_points.resize(3, 6);
  job.request.via_points << 0, 0, 0, 0, 0, 0,  //
      10.5, 20.25, -3.125, 100, 50, 7,         //
      200, 120, 3, 250, 200, -9;
  job.request.limits = Limits::symmetric(6, 200.0, 2000.0, 2222.22);
  job.has_limits = true;
  EncodeOptions o;
  o.job_id = 9;
  o.axes = 6;
  auto frames = encode_job(job, o);
  ASSERT_TRUE(frames.is_ok()) << frames.error().message;
  // BEGIN, 6 x 3 LIMIT, 3 x 6 POINT, COMMIT.
  ASSERT_EQ(frames.value().size(), 1u + 18u + 18u + 1u);
  EXPECT_EQ(frames.value()[19 + 5].data[0], 0x15);  // point 0, axis c
  const auto body = std::span(frames.value()).first(frames.value().size() - 1);
  EXPECT_EQ(can::get_u16(frames.value().back().data.data() + 4), job_checksum(body));

  AssemblerSettings s;
  s.machine = machine(6);
  JobAssembler a(s);
  EXPECT_EQ(a.axes(), 6);
  std::optional<BusJob> got;
  for (const auto& f : frames.value()) {
    auto step = a.accept(std::get<Command>(decode_command(f, 6)));
    ASSERT_FALSE(step.reply && std::holds_alternative<Rejection>(*step.reply))
        << can::to_cansend(f) << " refused: " << to_string(std::get<Rejection>(*step.reply).code);
    if (step.job) got = step.job;
  }
  ASSERT_TRUE(got);
  EXPECT_TRUE(got->request.via_points.isApprox(job.request.via_points, 1e-12));
  EXPECT_DOUBLE_EQ(got->request.limits.axes[5].j_max, 2222.22);

  // Without the last frame of point 2 (its c), COMMIT finds two complete via points.
  JobAssembler short_of_one(s);
  std::vector<can::Frame> cut(frames.value().begin(), frames.value().end() - 2);
  for (const auto& f : cut) (void)short_of_one.accept(std::get<Command>(decode_command(f, 6)));
  auto step = short_of_one.accept(Commit{9, 3, job_checksum(cut)});
  ASSERT_TRUE(step.reply);
  EXPECT_EQ(std::get<Rejection>(*step.reply),
            (Rejection{9, 0x40, ProtocolError::kMissingPoints, 2, 2}));
}

TEST(Axes, TheAssemblerAndTheEncoderRefuseAnotherAxisCount) {
  AssemblerSettings two;
  two.machine = machine(2);
  JobAssembler a(two);
  EXPECT_EQ(a.axes(), 2);
  ASSERT_FALSE(a.accept(Begin{3, Method::k445, 0, 2, 1}).reply->index());  // Accepted
  // Commands built elsewhere (the control socket decodes as the bus does; this is the check
  // behind it): axis 2 of an XY table.
  auto r = a.accept(Point{3, 2, 0, 0});
  EXPECT_EQ(std::get<Rejection>(*r.reply),
            (Rejection{0, 0x12, ProtocolError::kUnknownCommand, 0, 0}));
  r = a.accept(Limit{3, 2, Quantity::kJerk, 100});
  EXPECT_EQ(std::get<Rejection>(*r.reply), (Rejection{3, 0x20, ProtocolError::kOutOfRange, 2, 2}));

  Job job;
  job.request.via_points = Eigen::MatrixXd::Zero(2, 3);
  EncodeOptions o;
  EXPECT_TRUE(encode_job(job, o));  // the 3-axis gantry's, by default
  o.axes = 4;
  auto e = encode_job(job, o);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().message, "the machine has 4 axes, the job has 3");
  job.request.via_points = Eigen::MatrixXd::Zero(2, 7);
  o.axes = 0;
  e = encode_job(job, o);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().message, "the job protocol carries 1..6 axes, the job has 7");
}

TEST(Axes, HomeAllHomesEveryAxisOfTheMachine) {
  for (int n : {1, 4, 6}) {
    test::SessionMachine m(machine(n));
    m.send(frame("680#46.01"));  // POWER on: standstill
    m.send(frame("680#52.FF"));
    bool homed = false;
    for (const auto& act : m.actions()) {
      if (act.kind == motion::ActionKind::kHome) {
        EXPECT_EQ(act.axes, (1u << n) - 1) << n << " axes";
        homed = true;
      }
    }
    EXPECT_TRUE(homed) << n << " axes";
  }
}

}  // namespace
}  // namespace gantry::daemon
