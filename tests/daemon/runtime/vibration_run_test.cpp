// Residual vibration end to end: gantryd's System on the in-process bus with a simulated drive
// whose axis carries a 4 Hz structural mode (damping 0.02). A short bus job, sent as frames, is
// timed against the mode configured for its axis ([axes.x] modes): the drive's model, fed with
// the targets the drive took, rings within the configured tolerance after the last one. The same
// job without the configuration rings more than fifty times as much. The harness checks p, v, a and
// j of every setpoint the RT loop commanded.

#include <grp.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "../../support/machine_axes.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/sim/axis_model.hpp"
#include "gantry_harness.hpp"
#include "identify_command.hpp"
#include "trace_command.hpp"

namespace gantry::runtime {
namespace {

// The structural mode of the simulated axis.
struct SimMode {
  double hz = 4.0;
  double damping = 0.02;
};
constexpr double kTarget = 15.0;  // mm, the end of a short move on x

// A one-axis machine (x); `modes` appended to its [axes.x] table.
cfg::Config machine(const std::string& modes) {
  auto c = cfg::parse_config(test::demo_config_with_axes({"x"}, modes), "vibration_run.toml");
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value().config;
}

// The drive's model fed with the targets it took, one per cycle at the nominal period, from rest
// at 0; then five periods of the mode at rest on the last target: the peak of |measured position -
// final| there. Replayed rather than sampled while the test runs, so that late wake-ups of a loaded
// host (a SYNC missed holds a target for two periods) are not counted against the timing.
double replay(const std::vector<std::int32_t>& targets, double period_s, SimMode mode) {
  sim::AxisParams p;
  p.mode_hz = mode.hz;
  p.mode_damping = mode.damping;
  sim::AxisModel axis(p);
  const int substeps = static_cast<int>(std::lround(period_s * 1e9 / p.substep_ns));
  const double dt = p.substep_ns * 1e-9;
  for (std::int32_t t : targets) {
    axis.set_demand(t / p.counts_per_mm);
    for (int k = 0; k < substeps; ++k) axis.step(dt);
  }
  const double final_mm = targets.empty() ? 0.0 : targets.back() / p.counts_per_mm;
  double peak = 0.0;
  for (double t = 0.0; t < 5.0 / mode.hz; t += dt) {
    axis.step(dt);
    peak = std::max(peak, std::abs(axis.measured_position() - final_mm));
  }
  return peak;
}

struct MoveResult {
  double residual_mm = 0.0;  // replay() of the drive's targets
  std::string log;
};

// Sends the move 0 -> kTarget as bus frames, waits for DONE and replays what the drive took;
// then `after` (the trace's fetch) while the system still runs.
MoveResult run_move(const cfg::Config& config, SimMode mode = {},
                    const std::function<void(Gantry&)>& after = {}) {
  auto text = std::make_shared<std::ostringstream>();
  auto log = std::make_shared<spdlog::logger>(
      "vibration_run", std::make_shared<spdlog::sinks::ostream_sink_mt>(*text));
  MoveResult out;
  {
    Gantry g(config, {}, log, [mode](std::vector<sim::DriveConfig>& drives) {
      for (auto& d : drives) {
        d.axis.mode_hz = mode.hz;
        d.axis.mode_damping = mode.damping;
      }
    });
    EXPECT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0))
        << "not ready";
    Job job;
    job.request.method = Method::k5455;
    job.request.via_points.resize(4, 1);  // 5455 on the bus takes 4 via points at least
    job.request.via_points << 0.0, 4.0, 10.0, kTarget;
    proto::EncodeOptions o;
    o.job_id = 3;
    o.start_when_planned = true;
    o.axes = 1;
    auto frames = proto::encode_job(job, o);
    EXPECT_TRUE(frames) << frames.error().message;
    g.send_frames(frames.value());
    EXPECT_TRUE(g.run_until([&] { return !g.replies_of<proto::Done>().empty(); }, 20.0))
        << "no DONE";
    for (const auto& rej : g.replies_of<proto::Rejection>()) {
      ADD_FAILURE() << "refused: command 0x" << std::hex << int(rej.command) << std::dec << ", "
                    << proto::to_string(rej.code) << ", index " << rej.index;
    }
    const auto dones = g.replies_of<proto::Done>();
    EXPECT_EQ(dones.size(), 1u);
    if (!dones.empty()) {
      EXPECT_EQ(dones[0].outcome, proto::Outcome::kCompleted);
    }
    // DONE comes when the RT loop has sent the last setpoint; the drive's record holds every
    // target it took, one per SYNC.
    g.run_for(0.05);
    std::vector<std::int32_t> targets;
    {
      std::lock_guard lock(g.sim().mutex());
      for (const auto& smp : g.sim().network().drives()[0]->record().samples())
        targets.push_back(smp.target);
    }
    EXPECT_FALSE(targets.empty());
    if (!targets.empty()) {
      EXPECT_EQ(targets.back(), std::lround(kTarget * 1000.0));
    }
    out.residual_mm = replay(targets, g.sys().period_s(), mode);
    if (after) after(g);
  }
  log->flush();
  out.log = text->str();
  return out;
}

TEST(VibrationRun, ABusJobTimedAgainstTheConfiguredModeLeavesItAtRest) {
  const cfg::Config c = machine("[[axes.x.modes]]\nfrequency = 4.0\ndamping = 0.02\n");
  ASSERT_EQ(c.residual_tolerance, 1e-3);  // the default: 1 um
  const MoveResult r = run_move(c);
  EXPECT_LE(r.residual_mm, c.residual_tolerance) << r.log;
  // The daemon's log says what the planner predicted, per mode and axis.
  EXPECT_NE(r.log.find("job 3: residual vibration predicted: x 4 Hz (damping 0.02) "),
            std::string::npos)
      << r.log;
  EXPECT_NE(r.log.find("(tolerance 1 um); "), std::string::npos) << r.log;
}

TEST(VibrationRun, WithoutTheModeTheSameJobRings) {
  const cfg::Config c = machine("");
  const MoveResult r = run_move(c);
  // 90 um (0.62 um with the mode configured), deterministic: the targets do not depend on timing.
  EXPECT_GT(r.residual_mm, 50.0 * c.residual_tolerance) << r.log;
  EXPECT_EQ(r.log.find("residual vibration predicted"), std::string::npos) << r.log;
}

// gantryctl identify on the whole stack: the move above without suppression, the trace kept for
// 2.5 s at rest and fetched through the control socket as gantryctl does; the fit finds the
// simulated drive's mode (frequency within 3 %, damping within 30 %), and the configuration it
// prints suppresses the residual to the tolerance.
class Identify : public ::testing::TestWithParam<SimMode> {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gantry-identify-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // The machine with a control socket and a trace that keeps 2.5 s at rest.
  std::string sections() const {
    const group* grp = ::getgrgid(::getegid());
    return "\n[access]\ncontrol_socket = \"" + dir_ + "/control\"\ncontrol_group = \"" +
           std::string(grp ? grp->gr_name : "root") + "\"\n\n[trace]\nsettle_cycles = 2500\n";
  }
  std::string dir_;
};

TEST_P(Identify, FindsTheDrivesModeAndItsValuesSuppressTheResidual) {
  const SimMode mode = GetParam();
  std::string csv;
  std::uint64_t missed = 0;  // late wake-ups of the RT loop from start to the trace's fetch
  const MoveResult plain = run_move(machine(sections()), mode, [&](Gantry& g) {
    ASSERT_TRUE(g.run_until([&] { return !g.sys().job_trace()->recording(); }, 10.0));
    auto client = cli::ControlClient::connect(dir_ + "/control", 0x681);
    ASSERT_TRUE(client) << client.error().message;
    auto t = cli::fetch_trace(*client.value(), 5.0, [&] { g.run_for(0.001); });
    ASSERT_TRUE(t) << t.error().message;
    std::ostringstream ss;
    cli::write_trace_csv(t.value(), ss);
    csv = ss.str();
    missed = g.sys().shared().overruns.load();
  });
  auto fit = cli::identify_from_trace_csv(csv, "trace", "x", 0.1, {});
  ASSERT_TRUE(fit) << fit.error().message;
  const cli::ModeFit& m = fit.value().mode;
  EXPECT_NEAR(m.frequency_hz, mode.hz, 0.03 * mode.hz);
  EXPECT_NEAR(m.damping, mode.damping, 0.3 * mode.damping);
  EXPECT_GE(fit.value().window_s, 2.0);
  // The lines gantryctl identify prints, as the configuration takes them.
  std::ostringstream modes;
  modes << std::setprecision(4) << "[[axes.x.modes]]\nfrequency = " << m.frequency_hz
        << "\ndamping = " << std::setprecision(3) << m.damping << "\n";
  const MoveResult suppressed = run_move(machine(modes.str()), mode);
  // The fit runs against the loop's wake-up times (the trace's t_woke): a period a loaded host's
  // loop missed is in them, as it is in the drive's motion, so the goal holds however many were
  // missed (with SYNCs x period as the time, 43 missed read 4.088 Hz and left 10 um of 90).
  EXPECT_TRUE(fit.value().timed);
  EXPECT_LE(suppressed.residual_mm, 1e-3) << missed << " periods missed; " << suppressed.log;
  EXPECT_GT(plain.residual_mm, 2.0 * 1e-3);  // 90 um at 4 Hz, 3.6 um at 8 Hz (damping 0.05)
  std::cout << "identified " << m.frequency_hz << " Hz, damping " << m.damping << " (" << missed
            << " periods missed); residual " << plain.residual_mm * 1e3 << " um without, "
            << suppressed.residual_mm * 1e3 << " um with\n";
}

INSTANTIATE_TEST_SUITE_P(Modes, Identify, ::testing::Values(SimMode{4.0, 0.02}, SimMode{8.0, 0.05}),
                         [](const ::testing::TestParamInfo<SimMode>& p) {
                           return std::to_string(static_cast<int>(p.param.hz)) + "Hz";
                         });

}  // namespace
}  // namespace gantry::runtime
