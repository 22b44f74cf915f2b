// What the RT loop spends when the setpoint ring runs dry during a move: planning the controlled
// stop from the last setpoint's p, v, a (once, in the first empty cycle) and evaluating it for
// every axis (each cycle of the ramp). Results: docs/benchmarks.md.

#include <benchmark/benchmark.h>

#include <array>

#include "gantry/controlled_stop.hpp"

namespace {

using gantry::AxisMotion;

// Three axes mid-move, accelerating and braking, from a state a job within the paper's limits
// (225, 2400, 2400) passes through: every axis can still stop within them.
constexpr std::array<AxisMotion, 3> kFrom = {
    {{120.0, 140.0, 600.0}, {40.0, -100.0, -600.0}, {60.0, 35.0, 300.0}}};

void BM_UnderrunStopPlan(benchmark::State& state) {
  const gantry::Limits limits = gantry::Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  if (!gantry::plan_controlled_stop(kFrom, limits).within_limits) {
    state.SkipWithError("the start state cannot stop within the limits");
    return;
  }
  for (auto _ : state) {
    auto stop = gantry::plan_controlled_stop(kFrom, limits);
    benchmark::DoNotOptimize(stop);
  }
}
BENCHMARK(BM_UnderrunStopPlan);

void BM_UnderrunStopThreeAxesOneCycle(benchmark::State& state) {
  const gantry::Limits limits = gantry::Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  const auto stop = gantry::plan_controlled_stop(kFrom, limits);
  double t = 0.0;
  for (auto _ : state) {
    for (int a = 0; a < 3; ++a) benchmark::DoNotOptimize(stop.state(a, t));
    t += 1e-3;
    if (t > stop.duration_s) t = 0.0;
  }
}
BENCHMARK(BM_UnderrunStopThreeAxesOneCycle);

}  // namespace

BENCHMARK_MAIN();
