// Interpolation time per method versus the number of via points (3 axes), to show linear growth,
// and sampling throughput. Run: build/tests/bench/interpolation_bench
// (results and the command line are in docs/benchmarks.md).

#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "gantry/interpolation.hpp"
#include "gantry/sampling.hpp"

namespace {

using namespace gantry;

InterpolationInput job(Method m, int points) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> pos(-300.0, 300.0), dur(0.1, 0.8);
  InterpolationInput in;
  in.method = m;
  in.via_points.resize(points, 3);
  for (int i = 0; i < points; ++i)
    for (int a = 0; a < 3; ++a) in.via_points(i, a) = pos(rng);
  for (int k = 0; k + 1 < points; ++k) in.durations.push_back(dur(rng));
  return in;
}

void BM_Interpolate(benchmark::State& state, Method m) {
  const InterpolationInput in = job(m, static_cast<int>(state.range(0)));
  Interpolator solver;
  Trajectory traj;
  // One solve before timing: the first call sizes the workspace, later ones reuse it, which is
  // how the optimiser uses the solver.
  if (!solver.build(in, traj)) state.SkipWithError("interpolation failed");
  for (auto _ : state) {
    if (!solver.build(in, traj)) state.SkipWithError("interpolation failed");
    benchmark::DoNotOptimize(traj.coefficients(0, 0));
  }
  state.SetComplexityN(state.range(0));
  state.counters["us_per_point"] = benchmark::Counter(
      static_cast<double>(state.range(0)) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert, benchmark::Counter::kIs1000);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {8, 64, 512, 4096, 32768, 100000}) b->Arg(n);
  b->Complexity(benchmark::oN)->Unit(benchmark::kMicrosecond);
}

BENCHMARK_CAPTURE(BM_Interpolate, m434, Method::k434)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Interpolate, m445, Method::k445)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Interpolate, m545, Method::k545)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Interpolate, m5455, Method::k5455)->Apply(sizes);

// Samples (t and p, v, a, j of three axes) per second, through a fixed buffer as the daemon does.
void BM_Sample(benchmark::State& state) {
  const auto r = interpolate(job(Method::k5455, 1000));
  const Trajectory& traj = r.value();
  const double period = 0.001;
  std::vector<double> buffer(4096 * sample_stride(3));
  std::size_t samples = 0;
  for (auto _ : state) {
    std::size_t done = 0, got = 0;
    while ((got = sample(traj, period, done, buffer)) > 0) done += got;
    samples += done;
    benchmark::DoNotOptimize(buffer.data());
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sample)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
