// The job trace store (runtime/trace_store.hpp), fed records as the RT loop pushes them: a job's
// first setpoint starts a trace, each row gets the actual position the drive reported at the
// next SYNC, the length is bounded (the rest counted, never allocated), and the trace ends once
// the axes have rested for the settling cycles.

#include "gantry/runtime/trace_store.hpp"

#include <gtest/gtest.h>

#include "../../support/alloc_counter.hpp"

namespace gantry::runtime {
namespace {

// A record of the loop's cycle `sync` for `job`: its setpoint `index`, a target of 10 x sync
// counts on every axis, and the actual the drives last reported: that of SYNC `sync - 1`, whose
// target had taken effect one SYNC before (so 10 x (sync - 2)). The loop woke for it at
// woke_ns(sync): 1 ms a cycle with up to 150 us of latency.
std::int64_t woke_ns(std::uint64_t sync) {
  return 7'000'000'000 + static_cast<std::int64_t>(sync) * 1'000'000 +
         static_cast<std::int64_t>(sync % 4) * 50'000;
}

SentSetpoint record(std::uint64_t sync, std::uint32_t job, std::uint32_t index, std::uint8_t flags,
                    bool moving) {
  SentSetpoint e;
  e.setpoint.job_id = job;
  e.setpoint.index = index;
  e.setpoint.flags = flags;
  for (int a = 0; a < 3; ++a) {
    e.setpoint.position[a] = 0.01 * static_cast<double>(sync) + a;
    e.setpoint.velocity[a] = moving ? 10.0 : 0.0;
    e.setpoint.acceleration[a] = moving ? -5.0 : 0.0;
    e.setpoint.jerk[a] = moving ? 100.0 * a : 0.0;
    e.targets[a] = static_cast<std::int32_t>(10 * sync);
    e.actual[a] = static_cast<std::int32_t>(10 * (sync - 2)) + a;
    e.actual_age[a] = 1;
    e.actual_valid[a] = true;
  }
  e.from_ring = moving;
  e.enabled = e.sent = true;
  e.sync = sync;
  e.moving = moving;
  e.woke_ns = woke_ns(sync);
  return e;
}

// A job of `n` setpoints from SYNC `from` on, then `rest` cycles at rest.
void feed_job(TraceStore& store, std::uint64_t from, std::uint32_t job, std::uint32_t n,
              std::uint32_t rest) {
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint8_t flags = (i == 0 ? kFirstOfJob : 0) | (i + 1 == n ? kLastOfJob : 0);
    store.add(record(from + i, job, i, flags, i + 1 < n));
  }
  for (std::uint32_t i = 0; i < rest; ++i) store.add(record(from + n + i, job, n - 1, 0, false));
}

// A velocity jog right after a job (within its settling cycles) ends the job's trace: it is no
// job.
TEST(TraceStore, AJogEndsTheTraceAndIsNotRecorded) {
  TraceStoreOptions o;
  o.capacity = 1000;
  o.settle_cycles = 10;
  TraceStore store(o);
  feed_job(store, 1, 4, 50, 3);  // 3 of its 10 settling cycles
  ASSERT_TRUE(store.recording());
  for (std::uint64_t s = 54; s < 80; ++s) {
    SentSetpoint e = record(s, 0, static_cast<std::uint32_t>(s - 53), kJogSetpoint, true);
    e.from_ring = false;
    store.add(e);
  }
  EXPECT_FALSE(store.recording());
  EXPECT_EQ(store.job_id(), 4u);
  ASSERT_EQ(store.rows().size(), 53u);
  for (const auto& r : store.rows()) EXPECT_FALSE(r.flags & kJogSetpoint);
}

// A jog by distance is recorded as a job is: it replaces the last job's trace from its first
// setpoint, its last one (at rest) is the trace's kLastOfJob and the settling cycles follow.
TEST(TraceStore, AJogByDistanceIsRecordedAsAJob) {
  TraceStoreOptions o;
  o.capacity = 1000;
  o.settle_cycles = 10;
  TraceStore store(o);
  feed_job(store, 1, 4, 50, 3);
  const std::uint64_t generation = store.generation();
  constexpr std::uint32_t kJog = 20;  // setpoints of the move, the last at rest
  for (std::uint32_t i = 1; i <= kJog; ++i) {
    const std::uint8_t flags =
        kJogSetpoint | kJogByDistance | (i == kJog ? static_cast<std::uint8_t>(kLastOfJob) : 0);
    SentSetpoint e = record(53 + i, 0, i, flags, i < kJog);
    e.from_ring = false;
    store.add(e);
  }
  EXPECT_TRUE(store.recording());
  EXPECT_EQ(store.generation(), generation + 1);
  EXPECT_EQ(store.job_id(), 0u);
  for (std::uint64_t s = 54 + kJog; s < 54 + kJog + 20; ++s) {
    SentSetpoint e = record(s, 0, kJog, kLastOfJob, false);  // held at rest, the jog bits gone
    e.from_ring = false;
    store.add(e);
  }
  EXPECT_FALSE(store.recording());
  ASSERT_EQ(store.rows().size(), kJog + o.settle_cycles);
  EXPECT_EQ(store.rows().front().index, 1u);
  EXPECT_TRUE(store.rows()[kJog - 1].flags & kLastOfJob);
  EXPECT_TRUE(store.rows()[kJog - 2].flags & kJogByDistance);
}

TEST(TraceStore, EveryRowIsTheCycleAndTheDrivesAnswerToIt) {
  TraceStoreOptions o;
  o.capacity = 1000;
  o.settle_cycles = 10;
  TraceStore store(o);
  for (std::uint64_t s = 1; s < 20; ++s) store.add(record(s, 0, 0, 0, false));  // idle: no trace
  EXPECT_TRUE(store.rows().empty());
  feed_job(store, 20, 3, 100, 30);
  EXPECT_EQ(store.job_id(), 3u);
  EXPECT_FALSE(store.recording());
  // 100 setpoints; the last one is at rest already, then 10 settling cycles.
  ASSERT_EQ(store.rows().size(), 110u);
  for (std::size_t k = 0; k < store.rows().size(); ++k) {
    const TraceRow& r = store.rows()[k];
    const std::uint64_t sync = 20 + k;
    EXPECT_EQ(r.sync, sync);
    EXPECT_EQ(r.index, std::min<std::uint32_t>(k, 99));
    EXPECT_EQ(r.time_us, (woke_ns(sync) - woke_ns(20)) / 1000) << "row " << k;
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(r.p[a], 0.01 * static_cast<double>(sync) + a);
      EXPECT_EQ(r.target[a], static_cast<std::int32_t>(10 * sync));
      // Where the axis got to with this target: reported at the next SYNC, read a cycle later.
      ASSERT_TRUE(r.actual_valid[a]) << "row " << k;
      EXPECT_EQ(r.actual[a], r.target[a] + a) << "row " << k;
    }
  }
  EXPECT_EQ(store.dropped(), 0u);
  EXPECT_EQ(store.lost(), 0u);
}

// A loop that woke late and skipped periods sent one SYNC for them: the time stamp says how long
// the cycle really was, the SYNC count does not.
TEST(TraceStore, TheTimeStampCountsThePeriodsALateLoopMissed) {
  TraceStoreOptions o;
  o.capacity = 100;
  o.settle_cycles = 5;
  TraceStore store(o);
  const std::int64_t late[] = {0, 0, 3'000'000, 3'000'000, 3'400'000, 3'400'000};
  for (std::uint32_t i = 0; i < 6; ++i) {
    SentSetpoint e = record(40 + i, 9, i, i == 0 ? kFirstOfJob : 0, true);
    e.woke_ns += late[i];
    store.add(e);
  }
  ASSERT_EQ(store.rows().size(), 6u);
  const std::int64_t expected_us[] = {0, 1'050, 5'100, 6'150, 7'400, 8'450};
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(store.rows()[k].time_us, expected_us[k]) << "row " << k;
    EXPECT_EQ(store.rows()[k].sync, 40 + k);
  }
  // A new job starts its clock again.
  feed_job(store, 200, 10, 3, 0);
  ASSERT_FALSE(store.rows().empty());
  EXPECT_EQ(store.rows().front().time_us, 0);
  EXPECT_EQ(store.rows()[1].time_us, (woke_ns(201) - woke_ns(200)) / 1000);
}

TEST(TraceStore, AStaleOrMissingAnswerLeavesTheActualUnknown) {
  TraceStoreOptions o;
  o.capacity = 100;
  o.settle_cycles = 5;
  TraceStore store(o);
  for (std::uint32_t i = 0; i < 10; ++i) {
    SentSetpoint e = record(100 + i, 1, i, i == 0 ? kFirstOfJob : 0, true);
    if (i == 5) e.actual_age[1] = 2;        // axis y's TPDO of SYNC 104 did not come
    if (i == 6) e.actual_valid[2] = false;  // axis z lost
    store.add(e);
  }
  const auto rows = store.rows();
  EXPECT_TRUE(rows[3].actual_valid[0]);
  EXPECT_FALSE(rows[3].actual_valid[1]);  // answered by SYNC 104, whose TPDO never came
  EXPECT_TRUE(rows[2].actual_valid[1]);   // the stale report is SYNC 103's: row 2, taken already
  EXPECT_FALSE(rows[4].actual_valid[2]);
  EXPECT_TRUE(rows[4].actual_valid[1]);
}

TEST(TraceStore, AFullTraceKeepsTheFirstCyclesCountsTheRestAndNeverAllocates) {
  TraceStoreOptions o;
  o.capacity = 64;
  o.settle_cycles = 10;
  TraceStore store(o);
  feed_job(store, 1, 1, 10, 20);  // a first job, to reach the state of one that ran before
  std::vector<SentSetpoint> records;
  for (std::uint32_t i = 0; i < 500; ++i) {
    records.push_back(
        record(100 + i, 2, i, (i == 0 ? kFirstOfJob : 0) | (i == 499 ? kLastOfJob : 0), i < 499));
  }
  test::start_counting_allocations();
  for (const auto& e : records) store.add(e);
  EXPECT_EQ(test::stop_counting_allocations(), 0);
  EXPECT_EQ(store.job_id(), 2u);
  EXPECT_EQ(store.rows().size(), 64u);
  EXPECT_EQ(store.rows().front().index, 0u);
  EXPECT_EQ(store.rows().back().index, 63u);
  EXPECT_EQ(store.dropped(), 500u - 64u);
  EXPECT_TRUE(store.recording());  // at rest for one cycle only: still settling
}

TEST(TraceStore, ANewJobReplacesTheTraceAndAStopRampBelongsToItsJob) {
  TraceStoreOptions o;
  o.capacity = 1000;
  o.settle_cycles = 5;
  TraceStore store(o);
  feed_job(store, 1, 1, 50, 0);
  const std::uint64_t g = store.generation();
  // Job 2 is stopped: its stop ramp (first of a stop ramp) stays in job 2's trace.
  for (std::uint32_t i = 0; i < 20; ++i)
    store.add(record(60 + i, 2, i, i == 0 ? kFirstOfJob : 0, true));
  EXPECT_EQ(store.generation(), g + 1);
  for (std::uint32_t i = 0; i < 10; ++i) {
    const std::uint8_t f = kStopRamp | (i == 0 ? kFirstOfJob : 0) | (i == 9 ? kLastOfJob : 0);
    store.add(record(80 + i, 2, i, f, i < 9));
  }
  for (std::uint32_t i = 0; i < 20; ++i) store.add(record(90 + i, 2, 9, 0, false));
  EXPECT_EQ(store.generation(), g + 1);
  EXPECT_EQ(store.job_id(), 2u);
  EXPECT_EQ(store.rows().size(), 20u + 10u + 5u);
  EXPECT_EQ(store.rows().front().sync, 60u);
  EXPECT_EQ(store.rows()[25].flags & kStopRamp, kStopRamp);
}

TEST(TraceStore, RecordsTheQueueCouldNotTakeAreCounted) {
  TraceStoreOptions o;
  o.capacity = 100;
  TraceStore store(o);
  store.add(record(10, 1, 0, kFirstOfJob, true));
  store.add(record(11, 1, 1, 0, true));
  store.add(record(15, 1, 5, 0, true));  // 12..14 were dropped by the full queue
  EXPECT_EQ(store.lost(), 3u);
  EXPECT_EQ(store.rows().size(), 3u);
}

}  // namespace
}  // namespace gantry::runtime
