// gantryctl identify's fit on gantry-sim's axis model (the servo loop and the structural mode the
// simulated drives run): a short move, then the measured position at rest in whole encoder counts,
// as a drive reports it. The mode is found to 3 % in frequency and 30 % in damping; the trace CSV
// path finds the window after the last setpoint; what cannot be fitted is refused with the reason.

#include "identify_command.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "gantry/sim/axis_model.hpp"
#include "mode_fit.hpp"

namespace gantry::cli {
namespace {

// The model driven by a 0.4 s cosine ramp of 20 mm, sampled every ms from `skip_s` after it
// ended for `window_s`, in counts of 1 um.
std::vector<double> ringing(double hz, double zeta, double skip_s, double window_s) {
  sim::AxisParams p;
  p.mode_hz = hz;
  p.mode_damping = zeta;
  sim::AxisModel axis(p);
  const double dt = p.substep_ns * 1e-9;
  const double ramp = 0.4;
  std::vector<double> y;
  int k = 0;
  for (double t = 0.0; t < ramp + skip_s + window_s; t += dt, ++k) {
    const double u = std::min(t / ramp, 1.0);
    axis.set_demand(10.0 * (1.0 - std::cos(std::numbers::pi * u)));
    axis.step(dt);
    if (t >= ramp + skip_s && k % 10 == 0) {
      y.push_back(std::round(axis.measured_position() * 1000.0) / 1000.0);
    }
  }
  return y;
}

TEST(ModeFit, FindsTheSimulatedModes) {
  for (auto [hz, zeta] : {std::pair{4.0, 0.02}, {8.0, 0.05}, {15.0, 0.02}, {2.5, 0.1}}) {
    const auto y = ringing(hz, zeta, 0.1, 2.0);
    auto fit = fit_damped_mode(y, 1e-3);
    ASSERT_TRUE(fit) << hz << " Hz: " << fit.error().message;
    EXPECT_NEAR(fit.value().frequency_hz, hz, 0.03 * hz);
    EXPECT_NEAR(fit.value().damping, zeta, 0.3 * zeta) << hz << " Hz";
    EXPECT_NEAR(fit.value().offset, 20.0, 1e-3);
    EXPECT_LT(fit.value().rms_misfit, 1e-3);  // about the counts' rounding
  }
}

TEST(ModeFit, RefusesWhatItCannotFit) {
  // No oscillation: the axis at rest, one count of noise.
  std::vector<double> flat(2000, 5.0);
  for (std::size_t i = 0; i < flat.size(); i += 7) flat[i] += 0.001;
  auto none = fit_damped_mode(flat, 1e-3);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("no oscillation clearly above the misfit"), std::string::npos)
      << none.error().message;
  // Less than two periods of a 4 Hz mode.
  auto short_window = fit_damped_mode(ringing(4.0, 0.02, 0.1, 0.3), 1e-3);
  ASSERT_FALSE(short_window);
  EXPECT_NE(short_window.error().message.find("fewer than two periods"), std::string::npos)
      << short_window.error().message;
  // Growing: not a mode at rest.
  std::vector<double> grow;
  for (int i = 0; i < 2000; ++i)
    grow.push_back(std::exp(0.5 * i * 1e-3) * std::sin(25.0 * i * 1e-3));
  auto growing = fit_damped_mode(grow, 1e-3);
  ASSERT_FALSE(growing);
  EXPECT_NE(growing.error().message.find("grows"), std::string::npos) << growing.error().message;
}

// A trace CSV as gantryctl trace writes it (docs/trace.md), x only: the job's last setpoint (flags
// 2) and the rows at rest that repeat it; a missing actual is interpolated.
TEST(Identify, FitsTheRowsAfterTheLastSetpointOfATraceCsv) {
  const auto y = ringing(6.0, 0.03, 0.0, 2.5);
  std::ostringstream csv;
  csv << "# job 7, 3000 cycles\n"
         "t,job,index,flags,x_p,x_v,x_a,x_j,x_target,x_actual,x_following_error\n";
  for (int i = 0; i < 500; ++i) {  // the move: a different signal, left out of the fit
    csv << i * 1e-3 << ",7," << i << ",0,1,1,1,1,1," << (i % 50) * 0.1 << ",0\n";
  }
  for (std::size_t i = 0; i < y.size(); ++i) {
    csv << (500 + i) * 1e-3 << ",7,500,2,20,0,0,0,20,";
    if (i != 900) csv << y[i];
    csv << "," << (i != 900 ? "0" : "") << "\n";
  }
  auto fit = identify_from_trace_csv(csv.str(), "run.csv", "x", 0.1, {});
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit.value().mode.frequency_hz, 6.0, 0.03 * 6.0);
  EXPECT_NEAR(fit.value().mode.damping, 0.03, 0.3 * 0.03);
  EXPECT_NEAR(fit.value().window_start_s, 0.6, 1e-9);
  EXPECT_EQ(fit.value().filled, 1);
  auto axis = identify_from_trace_csv(csv.str(), "run.csv", "y", 0.1, {});
  ASSERT_FALSE(axis);
  EXPECT_EQ(axis.error().message, "run.csv: no column y_actual (its axes: x)");
  auto running = identify_from_trace_csv("t,job,index,flags,x_actual\n0,1,0,1,0\n0.001,1,1,0,0.1\n",
                                         "run.csv", "x", 0.1, {});
  ASSERT_FALSE(running);
  EXPECT_NE(running.error().message.find("the trace has no last setpoint"), std::string::npos);
}

// A loop on a loaded host that woke a period late once every 40 cycles: the drive moved on for two
// periods between those SYNCs. Fitted against the rows' wake-up times (t_woke; a row's actual is
// the answer to the next SYNC, sampled when the loop woke for the next row) the mode is found to
// 0.2 %; against the SYNC count alone it reads 2.5 % high, as a trace without time stamps did.
TEST(Identify, FitsAgainstTheLoopsWakeUpTimesWhenItMissedPeriods) {
  const auto y = ringing(6.0, 0.03, 0.0, 3.2);  // one sample per ms of real time
  auto real_ms = [](int row) { return row + row / 40; };
  const int rows = 3000;
  ASSERT_LT(static_cast<std::size_t>(real_ms(rows)), y.size());
  auto csv = [&](bool with_woke) {
    std::ostringstream out;
    out << "t," << (with_woke ? "t_woke," : "") << "job,index,flags,x_actual\n";
    for (int r = 0; r < rows; ++r) {
      out << r * 1e-3 << ",";
      if (with_woke) out << real_ms(r) * 1e-3 << ",";
      out << "7," << std::min(r, 10) << "," << (r < 10 ? 0 : 2) << ","
          << y[static_cast<std::size_t>(real_ms(r + 1))] << "\n";
    }
    return out.str();
  };
  auto timed = identify_from_trace_csv(csv(true), "run.csv", "x", 0.1, {});
  ASSERT_TRUE(timed) << timed.error().message;
  EXPECT_TRUE(timed.value().timed);
  EXPECT_NEAR(timed.value().mode.frequency_hz, 6.0, 0.002 * 6.0);
  EXPECT_NEAR(timed.value().mode.damping, 0.03, 0.1 * 0.03);
  auto counted = identify_from_trace_csv(csv(false), "run.csv", "x", 0.1, {});
  ASSERT_TRUE(counted) << counted.error().message;
  EXPECT_FALSE(counted.value().timed);
  EXPECT_GT(counted.value().mode.frequency_hz, 1.02 * 6.0);
}

}  // namespace
}  // namespace gantry::cli
