// The job protocol on arbitrary frames, as gantryd takes them: the decoder, the access check, the
// job assembler, the state machine with its machine check at COMMIT, and the planner on every job
// the state machine hands out (a small evaluation budget keeps a run fast). Checked on every
// input: nothing crashes, every reply decodes, a job handed to the planner passes the machine
// check (workspace, limits, caps) again, and a plan that succeeds keeps the job's limits.
//
// Input: frames one after another, each a length byte (low 4 bits mod 9: the data length; bit 7:
// the frame came through the local control socket, not the bus) and the data bytes.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "gantry/motion/axis_group.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/machine_envelope.hpp"

namespace {

using namespace gantry;
using namespace gantry::daemon;

motion::AxisGroupSettings settings() {
  motion::AxisGroupSettings s;
  protocol::MachineEnvelope& m = s.assembler.machine;
  m.workspace_min = {0.0, 0.0, -20.0};
  m.workspace_max = {400.0, 300.0, 120.0};
  m.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  m.caps.max_points = 12;  // the planner's share of a run stays small
  m.caps.max_segments = 48;
  m.caps.max_duration_s = 120;
  s.queue_length = 2;
  s.bus_access.listed[static_cast<int>(protocol::BusCommand::kPower)] = false;  // local only
  return s;
}

void require(bool ok) {
  if (!ok) std::abort();
}

void check_replies(const motion::Output& out) {
  for (const auto& f : out.frames) require(protocol::decode_reply(f).has_value());
}

// The planner thread's part, in line: plan what the state machine hands out and report back.
void plan_jobs(motion::AxisGroup& g, const motion::Output& out, int depth = 0) {
  check_replies(out);
  if (!out.job || depth > 4) return;
  const protocol::MachineEnvelope& m = g.assembler().settings().machine;
  require(!protocol::check_job(out.job->request, m).has_value());
  PlanRequest r = out.job->request;
  r.options.max_evaluations = 60;
  r.options.max_large_job_evaluations = 20;
  r.options.virtual_point_starts = 1;
  auto plan = plan_time_optimal(r);
  // GANTRY_FUZZ_TRACE=1: which inputs reach the planner (for curating the corpus).
  static const bool trace = std::getenv("GANTRY_FUZZ_TRACE") != nullptr;
  if (trace) {
    std::fprintf(stderr, "job %d: %d via points x %d: %s\n", out.job->id,
                 static_cast<int>(r.via_points.rows()), r.repetitions,
                 plan ? "planned" : plan.error().message.c_str());
  }
  motion::PlanOutcome o;
  if (plan) {
    require(check_limits(plan.value().trajectory, r.limits, 1e-6).is_ok());
    o.total_time_s = plan.value().trajectory.duration();
  } else {
    o.result = protocol::ProtocolError::kPlanFailed;
  }
  plan_jobs(g, g.on_plan_done(out.job->id, o), depth + 1);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  motion::AxisGroup g(settings());
  check_replies(g.on_frame(can::Frame{0x680, 2, false, {0x46, 0x01}}, motion::Origin::kLocal));
  check_replies(g.on_drives_enabled());
  std::size_t i = 0;
  while (i < size) {
    const std::uint8_t head = data[i++];
    can::Frame f;
    f.id = 0x680;
    f.len = static_cast<std::uint8_t>((head & 0x0F) % 9);
    for (int b = 0; b < f.len && i < size; ++b) f.data[b] = data[i++];
    const auto origin = (head & 0x80) ? motion::Origin::kLocal : motion::Origin::kBus;
    (void)protocol::decode_command(f);
    (void)protocol::decode_command(f, protocol::kMaxAxes);  // POINT 0x13..0x15, axis bytes 3..5
    plan_jobs(g, g.on_frame(f, origin));
    // A started job ends, so that the queue moves on.
    if (g.state() == motion::State::kDiscreteMotion ||
        g.state() == motion::State::kContinuousMotion) {
      plan_jobs(g, g.on_motion_done(g.current_job(), 1'000'000'000));
    }
  }
  return 0;
}
