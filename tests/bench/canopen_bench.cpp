// CPU time of the CANopen master's cyclic path for the gantry's three drives: build three RPDO1s
// and the SYNC, parse three TPDO1s, supervise (TPDO age, heartbeats, CiA 402 step). The master is
// booted and enabled against the test fake drives first; the timed loop touches only the master.
#include <benchmark/benchmark.h>

#include <array>
#include <cstdint>
#include <stdexcept>

#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/master.hpp"
#include "gantry/canopen/pdo.hpp"
#include "rig.hpp"

namespace {

using gantry::can::Frame;
using namespace gantry::canopen;

// A master with three booted, enabled drives, ready for the timed loop.
struct EnabledMaster {
  testing::Rig rig{testing::gantry_config()};
  std::array<std::int32_t, 3> targets{0, 0, 0};
  std::array<Frame, 3> tpdos{};
  std::array<Frame, 3> heartbeats{};

  EnabledMaster() {
    rig.record = false;
    for (auto& d : rig.drives) d->record_controlwords = false;
    if (!rig.boot()) throw std::runtime_error("boot failed");
    rig.master.enable(rig.now);
    for (int i = 0; i < 50 && !rig.master.all_enabled(); ++i) rig.cycle(targets);
    if (!rig.master.all_enabled()) throw std::runtime_error("enable failed");
    // Past the drives' first operational heartbeats, whose state-change events are expected.
    rig.cycles(150, targets);
    while (rig.master.pop_event()) {
    }
    for (std::size_t i = 0; i < 3; ++i) {
      tpdos[i].id = tpdo_cob_id(0, static_cast<std::uint8_t>(i + 1));
      tpdos[i].len = 6;
      heartbeats[i].id = 0x700 + static_cast<std::uint32_t>(i + 1);
      heartbeats[i].len = 1;
      heartbeats[i].data[0] = 0x05;
    }
  }

  // The drives' answers to this cycle: operation enabled, at the commanded target.
  void make_feedback() {
    for (std::size_t i = 0; i < 3; ++i) {
      gantry::can::put_u16(&tpdos[i].data[0], 0x1237);
      gantry::can::put_i32(&tpdos[i].data[2], targets[i]);
    }
  }
};

void BM_MasterCycleThreeDrives(benchmark::State& state) {
  EnabledMaster m;
  gantry::can::FrameBuffer<16> out;
  std::int64_t now = m.rig.master.next_cycle_deadline();
  std::uint64_t events = 0;
  std::uint64_t cycle = 0;
  for (auto _ : state) {
    for (auto& t : m.targets) t += 7;
    out.clear();
    const CycleReport r = m.rig.master.cycle(now, m.targets, out);
    benchmark::DoNotOptimize(r);
    m.make_feedback();
    for (const auto& f : m.tpdos) m.rig.master.on_frame(f, now, out);
    // The drives' 100 ms heartbeats, so supervision stays on its healthy path.
    if (++cycle % 100 == 0) {
      for (const auto& f : m.heartbeats) m.rig.master.on_frame(f, now, out);
    }
    while (m.rig.master.pop_event()) ++events;
    benchmark::DoNotOptimize(out.frames().data());
    now += 1'000'000;
  }
  if (!m.rig.master.all_enabled() || out.overflow() != 0) state.SkipWithError("loop unhealthy");
  state.counters["frames_out"] = static_cast<double>(out.size());
  state.counters["events"] = static_cast<double>(events);
}
BENCHMARK(BM_MasterCycleThreeDrives);

void BM_ParseThreeTpdos(benchmark::State& state) {
  EnabledMaster m;
  gantry::can::FrameBuffer<16> out;
  m.make_feedback();
  const std::int64_t now = m.rig.now;
  for (auto _ : state) {
    for (const auto& f : m.tpdos) m.rig.master.on_frame(f, now, out);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ParseThreeTpdos);

void BM_PackRpdo1(benchmark::State& state) {
  std::int32_t target = 0;
  for (auto _ : state) {
    Frame f = pack_rpdo1(1, 0x0F, ++target);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_PackRpdo1);

}  // namespace

BENCHMARK_MAIN();
