// gantryctl identify --excite on the whole stack: gantryd's System on the in-process bus with a
// simulated drive whose axis carries a 4 Hz structural mode (damping 0.02), and gantryctl's own
// code run in a thread of its own against the control socket, as the binary runs it. The command
// makes its excitation move (a jog by distance), waits for the trace of it to end, and fits the
// mode within the tolerance of the identify tests (3 % / 30 %); nothing moved beyond the
// distance asked, and the harness checks p, v, a and j of every setpoint the RT loop commanded.
// The refusals (drives off, the end beyond a soft limit, an unknown axis, numbers that are none)
// each say why.

#include <grp.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "../../support/machine_axes.hpp"
#include "gantry_harness.hpp"
#include "identify_command.hpp"
#include "plan_command.hpp"

namespace gantry::runtime {
namespace {

constexpr double kModeHz = 4.0, kModeDamping = 0.02;

struct CliRun {
  int rc = -1;
  std::string out, err;
};

class IdentifyExcite : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/gantry-excite-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A one-axis machine (x, soft limits -10 .. 400 mm, the demo's limits) with a control socket
  // and a trace that keeps 2.5 s at rest after a move.
  cfg::Config machine() const {
    const group* grp = ::getgrgid(::getegid());
    const std::string extra = "\n[access]\ncontrol_socket = \"" + socket() +
                              "\"\ncontrol_group = \"" + (grp ? grp->gr_name : "root") +
                              "\"\n\n[trace]\nsettle_cycles = 2500\n";
    auto c = cfg::parse_config(test::demo_config_with_axes({"x"}, extra), "identify_excite.toml");
    EXPECT_TRUE(c) << (c ? "" : c.error().message);
    return c.value().config;
  }
  std::unique_ptr<Gantry> gantry() const {
    auto g = std::make_unique<Gantry>(machine(), StopPlanner{}, nullptr,
                                      [](std::vector<sim::DriveConfig>& drives) {
                                        for (auto& d : drives) {
                                          d.axis.mode_hz = kModeHz;
                                          d.axis.mode_damping = kModeDamping;
                                        }
                                      });
    EXPECT_TRUE(g->run_until([&] { return g->state() == motion::State::kStandstill; }, 10.0))
        << "not ready";
    return g;
  }
  std::string socket() const { return dir_ + "/control"; }

  // gantryctl identify with `args`, in a thread of its own, while this thread runs the daemon's
  // housekeeping (the control socket's side).
  static CliRun identify(Gantry* g, std::vector<std::string> args) {
    args.insert(args.begin(), {"gantryctl", "identify"});
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    CliRun r;
    std::ostringstream out, err;
    std::atomic<bool> done{false};
    std::thread cli([&] {
      r.rc = cli::run_identify(static_cast<int>(argv.size()), argv.data(), 2, out, err);
      done.store(true);
    });
    if (g) {
      // gantryctl's own timeouts (5 s per answer) end it; the bound is only for a hung test.
      EXPECT_TRUE(g->run_until([&] { return done.load(); }, 60.0));
    }
    cli.join();
    r.out = out.str();
    r.err = err.str();
    return r;
  }
  std::string dir_;
};

// The number after `label` in `text`, NaN when there is none.
double number_after(const std::string& text, const std::string& label) {
  const auto at = text.find(label);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + label.size(), nullptr);
}

TEST_F(IdentifyExcite, FindsTheModeByItsOwnMoveAndMovesNoFurther) {
  auto g = gantry();
  const std::size_t before = g->trace().size();
  const double start = g->sys().shared().commanded.read().position[0];
  const CliRun r = identify(g.get(), {"--axis", "x", "--excite", "--socket", socket()});
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("jog: x by 1 mm at up to 25 mm/s: accepted"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("jog: x at rest at the target (JOG_DISTANCE)"), std::string::npos) << r.out;
  const double hz = number_after(r.out, "axis x: mode of ");
  const double zeta = number_after(r.out, " Hz, damping ratio ");
  EXPECT_NEAR(hz, kModeHz, 0.03 * kModeHz) << r.out;
  EXPECT_NEAR(zeta, kModeDamping, 0.3 * kModeDamping) << r.out;
  EXPECT_NE(r.out.find("--suppress-mode "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[axes.x]\nmodes = [{frequency = "), std::string::npos) << r.out;
  // What the RT loop commanded from the command on: within the 1 mm of the move, ending on it
  // (its p, v, a and j within the machine's limits: the harness, at its end).
  g->run_for(0.01);
  ASSERT_GT(g->trace().size(), before + 100);
  for (std::size_t i = before; i < g->trace().size(); ++i) {
    const double p = g->trace()[i].setpoint.position[0];
    ASSERT_GE(p, start - 1e-9) << "setpoint " << i;
    ASSERT_LE(p, start + 1.0 + 1e-9) << "setpoint " << i;
  }
  EXPECT_NEAR(g->trace().back().setpoint.position[0], start + 1.0, 1e-9);
  std::cout << r.out;
}

TEST_F(IdentifyExcite, RefusedWithTheDrivesOffAndNothingMoves) {
  auto g = gantry();
  g->sys().controller().command(proto::Power{false});
  ASSERT_TRUE(g->run_until([&] { return !g->sys().shared().enabled.load(); }, 2.0));
  const double start = g->sys().shared().commanded.read().position[0];
  const CliRun r = identify(g.get(), {"--axis", "x", "--excite", "--socket", socket()});
  EXPECT_EQ(r.rc, cli::kExitRefused) << r.out << r.err;
  EXPECT_NE(r.err.find("gantryctl identify: rejected (wrong_state"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("mode of"), std::string::npos) << r.out;
  g->run_for(0.2);
  EXPECT_EQ(g->sys().shared().commanded.read().position[0], start);
}

TEST_F(IdentifyExcite, RefusedWhenTheMoveEndsBeyondASoftLimitAndNothingMoves) {
  auto g = gantry();
  const double start = g->sys().shared().commanded.read().position[0];
  const CliRun r =
      identify(g.get(), {"--axis", "x", "--excite", "--distance", "-20", "--socket", socket()});
  EXPECT_EQ(r.rc, cli::kExitRefused) << r.out << r.err;
  EXPECT_NE(r.err.find("gantryctl identify: rejected (outside_soft_limits"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("x by -20 mm would end beyond its soft limit (min_mm / max_mm)"),
            std::string::npos)
      << r.err;
  g->run_for(0.2);
  EXPECT_EQ(g->sys().shared().commanded.read().position[0], start);
}

// Checked before anything is sent: no daemon needed.
TEST_F(IdentifyExcite, AnUnknownAxisAndNumbersThatAreNoneAreUsageErrors) {
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"--axis", "q", "--excite"}, "gantryctl identify: unknown axis 'q'\n"},
      {{"--axis", "x", "--excite", "--distance", "abc"},
       "gantryctl identify: --distance must be a number of mm other than 0, within +-2000000 (1 "
       "um steps)\n"},
      {{"--axis", "x", "--excite", "--distance", "0"}, "--distance must be a number of mm other"},
      {{"--axis", "x", "--excite", "--distance", "0.0004"}, "(1 um steps)"},
      {{"--axis", "x", "--excite", "--distance", "nan"}, "--distance must be a number of mm"},
      {{"--axis", "x", "--excite", "--velocity", "0"},
       "gantryctl identify: --velocity must lie within 0.1 and 6553.5 mm/s\n"},
      {{"--axis", "x", "--excite", "--velocity", "7000"}, "--velocity must lie within 0.1"},
      {{"--axis", "x", "--excite", "--velocity", "fast"}, "--velocity must lie within 0.1"},
      {{"--axis", "x", "--distance", "1"},
       "gantryctl identify: --distance and --velocity shape the move of --excite\n"},
      {{"--axis", "x", "--excite", "--from-trace", "run.csv"},
       "gantryctl identify: --excite fits the trace of its own move, not --from-trace\n"},
  };
  for (const Case& c : cases) {
    const CliRun r = identify(nullptr, c.args);
    EXPECT_EQ(r.rc, cli::kExitUsage) << c.args.back();
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args.back() << ": " << r.err;
    EXPECT_EQ(r.out, "") << c.args.back();
  }
}

}  // namespace
}  // namespace gantry::runtime
