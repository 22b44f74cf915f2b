#include "gantry/runtime/trace_store.hpp"

#include <algorithm>

namespace gantry::runtime {

TraceStore::TraceStore(const TraceStoreOptions& options) : options_(options) {
  options_.axes = std::clamp(options_.axes, 1, kMaxAxes);
  // Filled once and emptied: every page of the store is touched here, at start, so the daemon's
  // resident memory does not grow while the first jobs fill it (6 axes x 30 000 rows are ~8 MB)
  // and no page fault comes later. clear() keeps the capacity.
  rows_.resize(options_.capacity);
  rows_.clear();
}

void TraceStore::drain(SetpointTrace& queue) {
  SentSetpoint e;
  while (queue.pop(e)) add(e);
}

void TraceStore::take_actuals(const SentSetpoint& e) {
  // The TPDO a drive sent last answered SYNC `sync - age`: the position the axis had reached
  // with the setpoint of the SYNC before (its target took effect there). That setpoint's row is
  // among the last few: search back.
  for (int a = 0; a < options_.axes; ++a) {
    if (!e.actual_valid[a] || e.actual_age[a] == 0 || e.actual_age[a] > e.sync) continue;
    const std::uint64_t answered = e.sync - e.actual_age[a];
    if (answered == 0) continue;
    const std::uint64_t wanted = answered - 1;
    for (std::size_t k = rows_.size(), seen = 0; k-- > 0 && seen < 8; ++seen) {
      TraceRow& r = rows_[k];
      if (r.sync < wanted) break;
      if (r.sync == wanted && r.sent) {
        r.actual[a] = e.actual[a];
        r.actual_valid[a] = true;
        break;
      }
    }
  }
}

void TraceStore::add(const SentSetpoint& e) {
  const Setpoint& s = e.setpoint;
  const bool job_start = e.from_ring && (s.flags & kFirstOfJob) && !(s.flags & kStopRamp);
  // A jog by distance is one finite move, recorded as a job is (its job id 0): the trace of the
  // excitation that gantryctl identify --excite fits. A velocity jog is not.
  const bool by_distance = (s.flags & kJogSetpoint) && (s.flags & kJogByDistance);
  if (job_start || (by_distance && s.index == 1)) {
    rows_.clear();  // keeps the capacity: no allocation
    job_id_ = s.job_id;
    dropped_ = lost_ = 0;
    ++generation_;
    start_ns_ = e.woke_ns;
    recording_ = true;
    settle_left_ = options_.settle_cycles + 1;
  } else if (!recording_ || ((s.flags & kJogSetpoint) && !by_distance)) {
    // A velocity jog is no job: it ends the job's trace, settle cycles or not (docs/jog.md).
    recording_ = false;
    take_actuals(e);  // the last rows' answers come a SYNC or two after the trace ended
    return;
  } else if (e.sync > last_sync_ + 1) {
    lost_ += e.sync - last_sync_ - 1;
  }
  last_sync_ = e.sync;
  take_actuals(e);
  if (rows_.size() < options_.capacity) {
    TraceRow r;
    r.job_id = s.job_id;
    r.index = s.index;
    r.flags = s.flags;
    r.from_ring = e.from_ring;
    r.enabled = e.enabled;
    r.sent = e.sent;
    r.moving = e.moving;
    r.sync = e.sync;
    r.time_us = (e.woke_ns - start_ns_) / 1000;
    for (int a = 0; a < options_.axes; ++a) {
      r.p[a] = s.position[a];
      r.v[a] = s.velocity[a];
      r.a[a] = s.acceleration[a];
      r.j[a] = s.jerk[a];
      r.target[a] = e.targets[a];
    }
    rows_.push_back(r);
  } else {
    ++dropped_;
  }
  // The job's last setpoint is at rest already (kLastOfJob): it and settle_cycles more are kept.
  if (e.moving) {
    settle_left_ = options_.settle_cycles + 1;
  } else if (settle_left_ <= 1) {
    recording_ = false;
  } else {
    --settle_left_;
  }
}

}  // namespace gantry::runtime
