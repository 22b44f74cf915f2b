// Wake-up latency, overruns and per-cycle compute time of gantryd's RT loop, running its real
// cycle body (CANopen master for three drives, setpoint ring, supervision) against simulated
// drives on the in-process bus. scripts/bench_rt.py runs it in alternating pairs with cyclictest
// at the same priority and period and prints the comparison (docs/benchmarks.md).
//
//   rt_loop_bench --period-us 1000 --seconds 60 --priority 80 [--job-trace 1]
//
// --job-trace 1 also hands every cycle's record to the daemon's job trace (docs/trace.md): the
// loop pushes it into the lock-free queue, a normal thread drains it into a TraceStore every ms.

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "gantry/runtime/cycle_loop.hpp"
#include "gantry/runtime/embedded_sim.hpp"
#include "gantry/runtime/rt_thread.hpp"
#include "gantry/runtime/trace_store.hpp"

using namespace gantry;
using namespace gantry::runtime;

int main(int argc, char** argv) {
  int period_us = 1000, seconds = 10, priority = 80, cpu = -1, job_trace = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (k == "--period-us")
      period_us = v;
    else if (k == "--seconds")
      seconds = v;
    else if (k == "--priority")
      priority = v;
    else if (k == "--cpu")
      cpu = v;
    else if (k == "--job-trace")
      job_trace = v;
    else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (const Status mem = lock_process_memory(); !mem) {
    std::fprintf(stderr, "warning: %s\n", mem.message().c_str());
  }

  can::InProcessNetwork net([] { return monotonic_now_ns(); });
  can::InProcessBusOptions opt;
  opt.name = "master";
  opt.rx_capacity = 4096;
  auto bus = net.attach(opt);
  std::vector<sim::DriveConfig> drives(3);
  canopen::MasterConfig mc;
  mc.cycle_period_us = static_cast<std::uint32_t>(period_us);
  for (int i = 0; i < 3; ++i) {
    drives[i].node_id = static_cast<std::uint8_t>(i + 1);
    canopen::DriveSetup d;
    d.node_id = static_cast<std::uint8_t>(i + 1);
    d.cycle_period_us = static_cast<std::uint32_t>(period_us);
    mc.drives.push_back(d);
  }
  EmbeddedSim sim(net, drives);
  canopen::Master master(mc);
  SetpointRing ring(4096);
  RtEventQueue events(4096);
  RtShared shared;
  CycleConfig cc;
  CycleLoop loop(cc, *bus, master, ring, events, shared);
  SetpointTrace trace_queue(2048);
  TraceStore store(TraceStoreOptions{});
  std::atomic<bool> draining{true};
  std::thread drainer;
  if (job_trace) {
    loop.set_job_trace(&trace_queue);
    drainer = std::thread([&] {
      while (draining.load()) {
        store.drain(trace_queue);
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
  }
  sim.start(monotonic_now_ns());
  loop.start(monotonic_now_ns());
  sim.run_thread(100'000);

  RtThread rt;
  RtThreadOptions o;
  o.period_ns = std::int64_t{period_us} * 1000;
  o.priority = priority;
  o.cpu = cpu;
  rt.start(o, [&](std::int64_t now) { loop.run_once(now); });
  if (!rt.realtime()) std::fprintf(stderr, "warning: %s\n", rt.warning().c_str());
  // Bring the drives to operation enabled so the measured cycles carry real traffic.
  for (int i = 0; i < 5000 && !shared.booted.load(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  shared.enable.post();
  std::this_thread::sleep_for(std::chrono::seconds(seconds));
  rt.stop();
  sim.stop_thread();
  draining = false;
  if (drainer.joinable()) drainer.join();

  const auto lat = rt.latency().summary();
  const auto cmp = rt.compute().summary();
  std::printf(
      "{\"period_us\": %d, \"seconds\": %d, \"job_trace\": %d, \"realtime\": %s, \"enabled\": %s, "
      "\"cycles\": %llu, "
      "\"overruns\": %llu, \"latency_us\": {\"min\": %.1f, \"avg\": %.1f, \"p99\": %.1f, "
      "\"p999\": %.1f, \"max\": %.1f}, \"compute_us\": {\"avg\": %.2f, \"p99\": %.1f, \"max\": "
      "%.1f}}\n",
      period_us, seconds, job_trace, rt.realtime() ? "true" : "false",
      shared.enabled.load() ? "true" : "false", static_cast<unsigned long long>(rt.cycles()),
      static_cast<unsigned long long>(rt.overruns()), lat.min_us, lat.avg_us, lat.p99_us,
      lat.p999_us, lat.max_us, cmp.avg_us, cmp.p99_us, cmp.max_us);
  return 0;
}
