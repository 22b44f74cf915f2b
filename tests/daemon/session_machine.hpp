#pragma once
// A state machine with a stand-in runtime for the protocol tests: frames go in, replies come out;
// the drives enable at once when asked, and the planner / RT loop answers come from the test.

#include <optional>
#include <vector>

#include "gantry/motion/axis_group.hpp"

namespace gantry::daemon::test {

// The machine of systemd/gantryd.toml (the configuration test checks that file separately).
inline protocol::MachineEnvelope example_machine() {
  protocol::MachineEnvelope m;
  m.workspace_min = {0.0, 0.0, -20.0};
  m.workspace_max = {400.0, 300.0, 120.0};
  m.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  return m;
}

class SessionMachine {
 public:
  explicit SessionMachine(protocol::MachineEnvelope machine = example_machine(),
                          int max_points = 1000, int queue = 4)
      : machine_(machine), group_(settings(machine, max_points, queue)) {}

  static motion::AxisGroupSettings settings(const protocol::MachineEnvelope& m, int max_points,
                                            int queue) {
    motion::AxisGroupSettings s;
    s.assembler.machine = m;
    s.assembler.machine.caps.max_points = max_points;
    s.queue_length = queue;
    return s;
  }

  std::vector<can::Frame> send(const can::Frame& f) { return run(group_.on_frame(f)); }

  // The runtime's answer that produces `want` (PLAN_RESULT, PROGRESS or DONE completed).
  std::vector<can::Frame> runtime_event_for(const can::Frame& want) {
    const auto reply = protocol::decode_reply(want);
    if (!reply) return {};
    if (const auto* p = std::get_if<protocol::PlanResult>(&*reply)) {
      motion::PlanOutcome o;
      o.result = p->result;
      o.budget_exhausted = p->budget_exhausted;
      o.total_time_s = (p->total_time_ms - 0.5) / 1000.0;  // the daemon rounds up to whole ms
      return run(group_.on_plan_done(p->job, o));
    }
    if (const auto* p = std::get_if<protocol::Progress>(&*reply)) {
      auto f = group_.progress(std::int64_t{p->elapsed_ms} * 1000000);
      if (!f) return {};
      return {*f};
    }
    if (const auto* d = std::get_if<protocol::Done>(&*reply)) {
      if (const auto jog = protocol::jog_ended(*d)) {
        // The end of a jog: what the RT loop reports once the axis is at rest.
        return run(group_.on_jog_done(jog->why, std::int64_t{d->elapsed_ms} * 1000000));
      }
      if (d->job == 0) {
        // The end of a HOME: what the runtime reports once the drives are homed.
        if (d->outcome == protocol::Outcome::kCompleted) {
          group_.set_homed(d->home_axis == protocol::kAllAxes ? 0x07 : 1u << d->home_axis);
        }
        return run(group_.on_homing_done(std::int64_t{d->elapsed_ms} * 1000000));
      }
      if (d->outcome == protocol::Outcome::kCompleted) {
        return run(group_.on_motion_done(d->job, std::int64_t{d->elapsed_ms} * 1000000));
      }
      if (d->outcome == protocol::Outcome::kStopped || d->outcome == protocol::Outcome::kAborted) {
        return run(group_.on_stop_done(std::int64_t{d->elapsed_ms} * 1000000));
      }
    }
    return {};
  }

  std::vector<can::Frame> run(motion::Output out) {
    std::vector<can::Frame> frames = out.frames;
    actions_.insert(actions_.end(), out.actions.begin(), out.actions.end());
    if (out.job) planned_ = out.job;
    for (const auto& a : out.actions) {
      if (a.kind == motion::ActionKind::kEnableDrives) {
        auto more = run(group_.on_drives_enabled());
        frames.insert(frames.end(), more.begin(), more.end());
      }
    }
    return frames;
  }

  motion::AxisGroup& group() { return group_; }
  const protocol::MachineEnvelope& machine() const { return machine_; }
  const std::optional<protocol::BusJob>& planned_job() const { return planned_; }
  const std::vector<motion::Action>& actions() const { return actions_; }

 private:
  protocol::MachineEnvelope machine_;
  motion::AxisGroup group_;
  std::optional<protocol::BusJob> planned_;
  std::vector<motion::Action> actions_;
};

}  // namespace gantry::daemon::test
