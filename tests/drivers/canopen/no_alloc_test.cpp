// The per-cycle path of the master must not touch the heap. This binary links a counting global
// operator new (alloc_counter.cpp) and checks 1000 booted, enabled, streaming cycles.
#include <gtest/gtest.h>

#include <array>

#include "alloc_counter.hpp"
#include "rig.hpp"

namespace gantry::canopen {
namespace {

using testing::gantry_config;
using testing::Rig;

struct Counting {
  Counting() { gantry::testing::set_counting(true); }
  ~Counting() { gantry::testing::set_counting(false); }
};

TEST(NoAlloc, CounterWorks) {
  const auto before = gantry::testing::allocations();
  {
    Counting c;
    // A direct call: a new-expression paired with delete may legally be optimised away.
    void* p = ::operator new(16);
    ::operator delete(p);
  }
  EXPECT_EQ(gantry::testing::allocations() - before, 1u);
}

TEST(NoAlloc, ThousandCyclesOfThreeDrives) {
  Rig rig(gantry_config());
  rig.record = false;
  for (auto& d : rig.drives) d->record_controlwords = false;
  ASSERT_TRUE(rig.boot());
  rig.master.enable(rig.now);
  std::array<std::int32_t, 3> t{0, 0, 0};
  for (int i = 0; i < 50 && !rig.master.all_enabled(); ++i) rig.cycle(t);
  ASSERT_TRUE(rig.master.all_enabled());
  rig.cycle(t);  // the enable requests report "done" at their next step
  while (rig.master.pop_event()) {
  }

  // From here on: what the RT loop does per cycle, including receiving TPDOs and heartbeats,
  // supervision, draining events and the idle poll().
  can::FrameBuffer<64> out;
  can::FrameBuffer<64> back;
  std::uint64_t events = 0;
  Event last_event{};
  const auto before = gantry::testing::allocations();
  {
    Counting counting;
    for (int k = 0; k < 1000; ++k) {
      for (auto& v : t) v += 3;
      rig.now = rig.master.next_cycle_deadline();
      out.clear();
      rig.master.cycle(rig.now, t, out);
      back.clear();
      for (const auto& f : out.frames()) {
        for (auto& d : rig.drives) d->on_frame(f, back);
      }
      for (auto& d : rig.drives) d->tick(rig.now, back);
      out.clear();
      for (const auto& f : back.frames()) rig.master.on_frame(f, rig.now, out);
      rig.master.poll(rig.now, out);
      while (auto e = rig.master.pop_event()) {
        // The drives' heartbeats report pre-operational -> operational once; anything else
        // would mean the loop is not healthy.
        if (e->kind == EventKind::kNmtStateChanged && e->code == 0x05) continue;
        ++events;
        last_event = *e;
      }
    }
  }
  EXPECT_EQ(gantry::testing::allocations() - before, 0u);
  // The loop did real work: the drives followed the streamed targets.
  EXPECT_EQ(rig.drive(0).actual(), 3000);
  EXPECT_TRUE(rig.master.all_enabled());
  EXPECT_EQ(events, 0u) << to_string(last_event.kind) << " node " << int{last_event.node};
}

}  // namespace
}  // namespace gantry::canopen
