// The published table of bad input (docs/bad-input.md). Every bad input the project promises to
// refuse is tried on the code that refuses it: the job-frame decoder, the job assembler and the
// state machine (daemon/protocol, daemon/motion), the machine check at COMMIT, the job-file
// parser, the configuration parser and gantryd's own start-up (the real binary). For every row
// the test checks the documented code or message, that nothing was planned, started, stopped or
// disabled because of it, and that the same object takes a valid job afterwards. The rows are
// rendered as a markdown table and compared with the checked-in page, so the page cannot drift
// from the code; GANTRY_UPDATE_DOCS=1 rewrites the page's table instead.
//
// This file makes the rows of the bus frames and job files; bad_input_rows.hpp says where the
// others are made.

#include <grp.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bad_input_rows.hpp"
#include "control_client.hpp"
#include "gantry/can/frame_text.hpp"
#include "gantry/config/config.hpp"
#include "gantry/config/file_permissions.hpp"
#include "gantry/job_file.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/checksum.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "gantry/protocol/reply_text.hpp"
#include "gantry/runtime/control_socket.hpp"
#include "gantry/runtime/rt_thread.hpp"

namespace gantry::daemon {
namespace {

using namespace bad_input;  // NOLINT(google-build-using-namespace): the table's own vocabulary
using motion::ActionKind;
using motion::State;
using protocol::ProtocolError;
using protocol::Rejection;

constexpr const char* kDoc = GANTRY_SOURCE_DIR "/docs/bad-input.md";
constexpr const char* kBegin = "<!-- table:begin -->";
constexpr const char* kEnd = "<!-- table:end -->";

// --- the bus: the state machine with a stand-in runtime ---------------------------------------

// The job of the cansend session in docs/job-protocol.md: 4 via points, 5455, machine limits.
Job session_job() {
  Job j;
  j.request.method = Method::k5455;
  j.request.via_points.resize(4, 3);
  j.request.via_points << 0, 0, 0, 50, 20, 5, 120, 60, 10, 200, 100, 0;
  return j;
}

std::vector<can::Frame> job_frames(const Job& job, std::uint8_t id, bool autostart = false) {
  protocol::EncodeOptions o;
  o.job_id = id;
  o.start_when_planned = autostart;
  auto f = protocol::encode_job(job, o);
  EXPECT_TRUE(f.is_ok()) << (f.is_ok() ? "" : f.error().message);
  return f.is_ok() ? f.value() : std::vector<can::Frame>{};
}

can::Frame frame_of(const std::string& text) {
  auto f = can::parse_cansend(text);
  EXPECT_TRUE(f.has_value()) << text;
  return f.value_or(can::Frame{});
}

std::string hex_bytes(const can::Frame& f) {
  std::string s;
  char b[4];
  for (int i = 0; i < f.len; ++i) {
    std::snprintf(b, sizeof b, i ? " %02X" : "%02X", f.data[i]);
    s += b;
  }
  return s;
}

// "680#40.07.0400.EB07": the grouping of docs/job-protocol.md (COMMIT is the only computed frame).
std::string commit_text(const can::Frame& f) {
  const std::string h = can::to_cansend(f);  // 680#40070400EB07
  return h.substr(0, 6) + "." + h.substr(6, 2) + "." + h.substr(8, 4) + "." + h.substr(12, 4);
}

std::optional<protocol::Reply> reply_of(const can::Frame& f) { return protocol::decode_reply(f); }

// What the user sees of a reply: its bytes on the bus (candump) and gantryctl's line for it.
std::string seen(const can::Frame& f) {
  auto r = reply_of(f);
  EXPECT_TRUE(r.has_value()) << can::to_cansend(f);
  if (!r) return "?";
  std::string s = code_span(hex_bytes(f)) + " ";
  if (const auto* j = std::get_if<protocol::Rejected>(&*r)) {
    s += "(code " + std::to_string(static_cast<int>(j->code)) + ") ";
  }
  if (const auto* p = std::get_if<protocol::PlanResult>(&*r);
      p && p->result != ProtocolError::kOk) {
    s += "(code " + std::to_string(static_cast<int>(p->result)) + ") ";
  }
  return s + protocol::to_text(*r);
}

bool is_rejected(const std::vector<can::Frame>& replies) {
  return std::any_of(replies.begin(), replies.end(), [](const can::Frame& f) {
    auto r = reply_of(f);
    return r && std::holds_alternative<protocol::Rejected>(*r);
  });
}

struct Snapshot {
  State state = State::kDisabled;
  std::uint8_t current = 0;
  int queued = 0;
  bool open = false;
  std::uint8_t open_job = 0;
  std::vector<std::string> open_frames;  // what the open job holds so far (order, checksum)
  bool operator==(const Snapshot&) const = default;
};

class Rig {
 public:
  explicit Rig(const config::Config& c)
      : settings_(config::axis_group_settings(c)), group_(settings_), queue_length_(c.job_queue) {}

  struct Step {
    std::vector<can::Frame> replies;
    std::vector<motion::Action> actions;
  };

  // The runtime's side: drives enable at once when asked; planner and RT loop are the caller's.
  Step absorb(motion::Output out) {
    Step s{out.frames, out.actions};
    if (out.job) planned_ = out.job;
    all_actions_.insert(all_actions_.end(), out.actions.begin(), out.actions.end());
    for (const auto& a : out.actions) {
      if (a.kind == ActionKind::kEnableDrives) {
        Step more = absorb(group_.on_drives_enabled());
        s.replies.insert(s.replies.end(), more.replies.begin(), more.replies.end());
        s.actions.insert(s.actions.end(), more.actions.begin(), more.actions.end());
      }
    }
    return s;
  }

  // A frame from the bus (what the rows try), or from the local control socket (how the cases
  // are set up and the machine is proven usable, whatever the bus may do).
  Step send(const can::Frame& f, motion::Origin origin = motion::Origin::kBus) {
    Step s = absorb(group_.on_frame(f, origin));
    if (f.len >= 2 && !is_rejected(s.replies)) {
      const std::uint8_t cmd = f.data[0], id = f.data[1];
      if (cmd == 0x01) {
        held_[id] = {f};
      } else if ((cmd >= 0x10 && cmd <= 0x12) || cmd == 0x20 || cmd == 0x30) {
        held_[id].push_back(f);
      } else if (cmd == 0x40) {
        held_.erase(id);
      }
    }
    return s;
  }
  Step send(const std::string& text, motion::Origin origin = motion::Origin::kBus) {
    return send(frame_of(text), origin);
  }

  // COMMIT of `id` with the true sum of the frames the daemon holds for it.
  can::Frame commit_frame(std::uint8_t id, std::uint16_t points) const {
    auto it = held_.find(id);
    const std::uint16_t sum =
        it == held_.end() ? 0 : protocol::job_checksum(std::span<const can::Frame>(it->second));
    return protocol::encode_command(protocol::Commit{id, points, sum}, settings_.ids.command());
  }

  // Every frame of `job` but COMMIT, then COMMIT with the true sum; the replies of COMMIT.
  Step send_job(const Job& job, std::uint8_t id, std::size_t from = 0, bool autostart = false,
                motion::Origin origin = motion::Origin::kLocal) {
    const auto frames = job_frames(job, id, autostart);
    for (std::size_t i = from; i + 1 < frames.size(); ++i) {
      Step s = send(frames[i], origin);
      EXPECT_FALSE(is_rejected(s.replies)) << can::to_cansend(frames[i]);
    }
    return send(commit_frame(id, static_cast<std::uint16_t>(job.request.via_points.rows())),
                origin);
  }

  Snapshot snapshot() const {
    Snapshot s{group_.state(),           group_.current_job(),
               group_.queued(),          group_.assembler().open(),
               group_.assembler().job(), {}};
    if (s.open) {
      auto it = held_.find(s.open_job);
      if (it != held_.end()) {
        for (const auto& f : it->second) s.open_frames.push_back(can::to_cansend(f));
      }
    }
    return s;
  }

  // A valid job goes through afterwards: the object is still usable. ErrorStop is left with RESET
  // and Disabled with POWER on, as an operator would; a job being assembled is finished if what
  // the daemon holds of it is the start of the session job, else started over with BEGIN.
  void prove_usable(const std::string& what) {
    SCOPED_TRACE(what);
    if (group_.state() == State::kErrorStop) {
      EXPECT_FALSE(is_rejected(send("680#44", motion::Origin::kLocal).replies));
    }
    if (group_.state() == State::kDisabled) {
      group_.set_drives_missing(0);  // the missing drive came: POWER goes through
      EXPECT_FALSE(is_rejected(send("680#46.01", motion::Origin::kLocal).replies));
    }
    ASSERT_NE(group_.state(), State::kDisabled);
    // A jog is let go (the RT loop brings the axis to rest), and the axes that must be are
    // homed, as an operator would.
    if (group_.jogging()) absorb(group_.on_jog_done(protocol::JogEnd::kDeadman, 1'000'000));
    group_.set_homed(settings_.homing_required);
    if (group_.current_job() != 0 && group_.queued() >= queue_length_) {
      absorb(group_.on_motion_done(group_.current_job(), 1'000'000'000));  // a place comes free
    }
    const int ahead = group_.queued() + (group_.current_job() != 0 ? 1 : 0);
    const bool idle = group_.current_job() == 0;
    const int queued = group_.queued();
    std::uint8_t id = 9;
    std::size_t from = 0;
    if (group_.assembler().open()) {
      id = group_.assembler().job();
      const auto want = job_frames(session_job(), id);
      const auto& have = held_[id];
      if (have.size() < want.size() && std::equal(have.begin(), have.end(), want.begin())) {
        from = have.size();
      }
    } else {
      while (group_.current_job() == id || id_queued(id)) ++id;
    }
    Step s = send_job(session_job(), id, from);
    ASSERT_FALSE(s.replies.empty());
    EXPECT_EQ(reply_of(s.replies[0]),
              protocol::Reply(protocol::Accepted{id, 0x40, static_cast<std::uint8_t>(ahead)}))
        << seen(s.replies[0]);
    if (idle) {
      EXPECT_TRUE(std::count(s.actions.begin(), s.actions.end(),
                             motion::Action{ActionKind::kPlan, id}) == 1);
    } else {
      EXPECT_EQ(group_.queued(), queued + 1);
    }
  }

  motion::AxisGroup& group() { return group_; }
  const protocol::MachineEnvelope& machine() const { return settings_.assembler.machine; }
  const std::vector<motion::Action>& all_actions() const { return all_actions_; }
  // The last job the state machine handed to the planner.
  const std::optional<protocol::BusJob>& planned() const { return planned_; }

 private:
  bool id_queued(std::uint8_t id) const {
    // The group does not list its queue; the ids of this test's queued jobs are 2..5.
    return group_.queued() > 0 && id >= 2 && id <= 5;
  }

  motion::AxisGroupSettings settings_;
  motion::AxisGroup group_;
  int queue_length_;
  std::map<std::uint8_t, std::vector<can::Frame>> held_;  // accepted frames of each open job
  std::vector<motion::Action> all_actions_;
  std::optional<protocol::BusJob> planned_;
};

// Where the machine is when the bad frame comes.
enum class Ctx {
  kDisabled,          // drives off (no POWER yet)
  kStandstill,        // powered, nothing queued
  kPlanning,          // job 1 committed, its plan not ready
  kMoving,            // job 1 moving (DiscreteMotion)
  kQueueFull,         // job 1 moving, jobs 2..5 queued (job_queue = 4)
  kErrorStop,         // a drive's heartbeat was lost
  kJogging,           // powered, x jogging at +10 mm/s
  kJogStopped,        // powered, x's jog stopped by the dead-man, no JOG 0 since
  kWaitingForDrives,  // drives off, axis z's drive not configured yet
};

void enter(Rig& r, Ctx c) {
  if (c == Ctx::kDisabled) return;
  if (c == Ctx::kWaitingForDrives) {
    r.group().set_drives_missing(0b100);
    return;
  }
  r.send("680#46.01", motion::Origin::kLocal);
  ASSERT_EQ(r.group().state(), State::kStandstill);
  if (c == Ctx::kStandstill) return;
  if (c == Ctx::kJogging || c == Ctx::kJogStopped) {
    r.send("680#50.00.00.E8030000.00", motion::Origin::kLocal);
    ASSERT_EQ(r.group().state(), State::kJogging);
    if (c == Ctx::kJogStopped) {
      r.absorb(r.group().on_jog_done(protocol::JogEnd::kDeadman, 300'000'000));
      ASSERT_EQ(r.group().state(), State::kStandstill);
    }
    return;
  }
  if (c == Ctx::kErrorStop) {
    r.absorb(r.group().on_fault(protocol::FaultCode::kHeartbeatLost, 1, 0));
    ASSERT_EQ(r.group().state(), State::kErrorStop);
    return;
  }
  r.send_job(session_job(), 1);
  ASSERT_EQ(r.group().state(), State::kPlanning);
  if (c == Ctx::kPlanning) return;
  r.absorb(r.group().on_plan_done(1, motion::PlanOutcome{ProtocolError::kOk, 2.0, false}));
  r.send("680#41.01", motion::Origin::kLocal);
  ASSERT_EQ(r.group().state(), State::kDiscreteMotion);
  if (c == Ctx::kMoving) return;
  for (std::uint8_t id = 2; id <= 5; ++id) r.send_job(session_job(), id);
  ASSERT_EQ(r.group().queued(), 4);
}

constexpr const char* kDecoder = "decoder";
constexpr const char* kAssembler = "assembler";
constexpr const char* kMachine = "machine check at COMMIT";
constexpr const char* kStateMachine = "state machine";
constexpr const char* kAccess = "access check (bus)";

struct BusCase {
  std::string what;
  const char* where;
  std::string frame;  // cansend; empty: COMMIT of job `commit_of` with the true sum
  Rejection want;
  Ctx ctx = Ctx::kStandstill;
  std::vector<std::string> before = {};  // frames that set the case up (all accepted)
  std::uint8_t commit_of = 0;
  std::string config_start = {}, config_line = {};  // one line of the configuration changed
};

// The frames of job 7 of the session: BEGIN, then point 0..3 (x, y, z each).
const std::string kBegin7 = "680#01.07.03.00.0400.0100";
const std::vector<std::string> kPoints7[4] = {
    {"680#10.07.0000.00000000", "680#11.07.0000.00000000", "680#12.07.0000.00000000"},
    {"680#10.07.0100.50C30000", "680#11.07.0100.204E0000", "680#12.07.0100.88130000"},
    {"680#10.07.0200.C0D40100", "680#11.07.0200.60EA0000", "680#12.07.0200.10270000"},
    {"680#10.07.0300.400D0300", "680#11.07.0300.A0860100", "680#12.07.0300.00000000"},
};

std::vector<std::string> frames7(int points, std::vector<std::string> tail = {}) {
  std::vector<std::string> v{kBegin7};
  for (int i = 0; i < points; ++i) v.insert(v.end(), kPoints7[i].begin(), kPoints7[i].end());
  v.insert(v.end(), tail.begin(), tail.end());
  return v;
}
// Job 7 with every point, one coordinate replaced (point, axis) by `frame`, and `extra` first.
std::vector<std::string> frames7_with(int point, int axis, const std::string& frame,
                                      std::vector<std::string> extra = {}) {
  std::vector<std::string> v{kBegin7};
  v.insert(v.end(), extra.begin(), extra.end());
  for (int i = 0; i < 4; ++i) {
    for (int a = 0; a < 3; ++a) v.push_back(i == point && a == axis ? frame : kPoints7[i][a]);
  }
  return v;
}

// Job 7 with every point and another BEGIN.
std::vector<std::string> frames7_begin(const std::string& begin) {
  std::vector<std::string> v = frames7(4);
  v[0] = begin;
  return v;
}

Row run_bus_case(const BusCase& c) {
  SCOPED_TRACE(c.what);
  const std::string text = c.config_start.empty()
                               ? example_text()
                               : edit(example_text(), c.config_start, c.config_line).text;
  Rig r(parsed(text));
  enter(r, c.ctx);
  for (const auto& b : c.before) {
    EXPECT_FALSE(is_rejected(r.send(b).replies)) << "set-up frame refused: " << b;
  }
  const can::Frame f = c.commit_of ? r.commit_frame(c.commit_of, 4) : frame_of(c.frame);
  const std::string shown = c.commit_of ? commit_text(f) : c.frame;
  // Rows said to be the decoder's are refused by the decoder alone, the others decode.
  const bool by_decoder = std::holds_alternative<Rejection>(protocol::decode_command(f));
  EXPECT_EQ(by_decoder, std::string(c.where) == kDecoder) << shown;

  const Snapshot before = r.snapshot();
  const Rig::Step s = r.send(f);
  EXPECT_EQ(s.replies.size(), 1u) << shown;
  std::string response = "(no reply)";
  if (!s.replies.empty()) {
    EXPECT_EQ(reply_of(s.replies[0]), protocol::Reply(c.want)) << seen(s.replies[0]);
    response = seen(s.replies[0]);
  }
  // Nothing planned, started, stopped, enabled or disabled; the state, the job, the queue and the
  // job being assembled are what they were.
  EXPECT_TRUE(s.actions.empty()) << shown;
  EXPECT_EQ(r.snapshot(), before) << shown;
  EXPECT_EQ(r.group().status().last_error, c.want.code);
  r.prove_usable(c.what);
  std::string input = c.what + ": " + code_span(shown);
  if (!c.config_start.empty()) input += " (configuration: " + code_span(c.config_line) + ")";
  return {input, c.where, response};
}

std::vector<BusCase> bus_cases() {
  const auto open7 = frames7(1);  // BEGIN job 7 and point 0: point 1 x is expected next
  const auto full7 = frames7(4);  // every point of job 7: COMMIT is expected next
  const std::uint8_t FF = protocol::kWholeFrame;
  using E = ProtocolError;
  return {
      // --- the decoder: one frame alone ---
      {"byte 0 is no command (0x99)",
       kDecoder,
       "680#99.07",
       {0, 0x99, E::kUnknownCommand, 0, 0},
       Ctx::kStandstill,
       open7},
      {"a POINT code for a fourth axis (0x13)",
       kDecoder,
       "680#13.07.0100.50C30000",
       {0, 0x13, E::kUnknownCommand, 0, 0},
       Ctx::kStandstill,
       open7},
      {"a reply code sent as a command (0x81)",
       kDecoder,
       "680#81.07.40.11.04.EB.07",
       {0, 0x81, E::kUnknownCommand, 0, 0},
       Ctx::kStandstill,
       open7},
      {"no data bytes",
       kDecoder,
       "680#",
       {0, 0, E::kUnknownCommand, 0, 0},
       Ctx::kStandstill,
       open7},
      {"a remote frame",
       kDecoder,
       "680#R",
       {0, 0, E::kUnknownCommand, 0, 0},
       Ctx::kStandstill,
       open7},
      {"BEGIN with 7 bytes",
       kDecoder,
       "680#01.07.03.00.0400.01",
       {7, 0x01, E::kBadLength, FF, 7},
       Ctx::kStandstill,
       open7},
      {"POINT_X with 7 bytes",
       kDecoder,
       "680#10.07.0100.50C300",
       {7, 0x10, E::kBadLength, FF, 7},
       Ctx::kStandstill,
       open7},
      {"POINT_Z with 2 bytes",
       kDecoder,
       "680#12.07",
       {7, 0x12, E::kBadLength, FF, 2},
       Ctx::kStandstill,
       open7},
      {"LIMIT with 5 bytes",
       kDecoder,
       "680#20.07.00.00.10",
       {7, 0x20, E::kBadLength, FF, 5},
       Ctx::kStandstill,
       open7},
      {"CYCLE_JERK with 4 bytes",
       kDecoder,
       "680#30.07.00.00",
       {7, 0x30, E::kBadLength, FF, 4},
       Ctx::kStandstill,
       open7},
      {"COMMIT with 5 bytes",
       kDecoder,
       "680#40.07.0400.EB",
       {7, 0x40, E::kBadLength, FF, 5},
       Ctx::kStandstill,
       full7},
      {"COMMIT with 8 bytes",
       kDecoder,
       "680#40.07.0400.EB07.0000",
       {7, 0x40, E::kBadLength, FF, 8},
       Ctx::kStandstill,
       full7},
      {"START without its job byte", kDecoder, "680#41", {0, 0x41, E::kBadLength, FF, 1}},
      {"START with 3 bytes", kDecoder, "680#41.07.00", {7, 0x41, E::kBadLength, FF, 3}},
      {"STOP without its job byte",
       kDecoder,
       "680#42",
       {0, 0x42, E::kBadLength, FF, 1},
       Ctx::kMoving},
      {"ABORT with 3 bytes",
       kDecoder,
       "680#43.00.00",
       {0, 0x43, E::kBadLength, FF, 3},
       Ctx::kStandstill,
       open7},
      {"RESET with 2 bytes",
       kDecoder,
       "680#44.00",
       {0, 0x44, E::kBadLength, FF, 2},
       Ctx::kErrorStop},
      {"STATUS_REQUEST with 8 bytes",
       kDecoder,
       "680#45.07.00.00.00.00.00.00",
       {0, 0x45, E::kBadLength, FF, 8}},
      {"POWER without its on byte",
       kDecoder,
       "680#46",
       {0, 0x46, E::kBadLength, FF, 1},
       Ctx::kDisabled},
      {"POWER with 3 bytes",
       kDecoder,
       "680#46.01.00",
       {0, 0x46, E::kBadLength, FF, 3},
       Ctx::kDisabled},
      {"HOME without its axis byte", kDecoder, "680#52", {0, 0x52, E::kBadLength, FF, 1}},
      {"BEGIN with job id 0", kDecoder, "680#01.00.03.00.0400.0100", {0, 0x01, E::kBadJobId, 1, 0}},
      {"POINT_X with job id 0",
       kDecoder,
       "680#10.00.0100.50C30000",
       {0, 0x10, E::kBadJobId, 1, 0},
       Ctx::kStandstill,
       open7},
      {"POINT_Y with job id 0",
       kDecoder,
       "680#11.00.0100.204E0000",
       {0, 0x11, E::kBadJobId, 1, 0},
       Ctx::kStandstill,
       open7},
      {"POINT_Z with job id 0",
       kDecoder,
       "680#12.00.0100.88130000",
       {0, 0x12, E::kBadJobId, 1, 0},
       Ctx::kStandstill,
       open7},
      {"LIMIT with job id 0",
       kDecoder,
       "680#20.00.00.00.10270000",
       {0, 0x20, E::kBadJobId, 1, 0},
       Ctx::kStandstill,
       open7},
      {"CYCLE_JERK with job id 0",
       kDecoder,
       "680#30.00.00.00.50C30000",
       {0, 0x30, E::kBadJobId, 1, 0},
       Ctx::kStandstill,
       open7},
      {"COMMIT with job id 0",
       kDecoder,
       "680#40.00.0400.EB07",
       {0, 0x40, E::kBadJobId, 1, 0},
       Ctx::kStandstill,
       full7},
      {"START with job id 0", kDecoder, "680#41.00", {0, 0x41, E::kBadJobId, 1, 0}, Ctx::kPlanning},
      {"BEGIN method 4 (0..3 exist)",
       kDecoder,
       "680#01.07.04.00.0400.0100",
       {7, 0x01, E::kOutOfRange, 2, 4},
       Ctx::kStandstill,
       open7},
      {"BEGIN method 0xFF",
       kDecoder,
       "680#01.07.FF.00.0400.0100",
       {7, 0x01, E::kOutOfRange, 2, 255},
       Ctx::kStandstill,
       open7},
      {"BEGIN flag bit 1 (reserved)",
       kDecoder,
       "680#01.07.03.02.0400.0100",
       {7, 0x01, E::kReservedNotZero, 3, 0},
       Ctx::kStandstill,
       open7},
      {"BEGIN flag bit 7 (reserved)",
       kDecoder,
       "680#01.07.03.80.0400.0100",
       {7, 0x01, E::kReservedNotZero, 3, 0},
       Ctx::kStandstill,
       open7},
      {"BEGIN with 0 points",
       kDecoder,
       "680#01.07.03.00.0000.0100",
       {7, 0x01, E::kOutOfRange, 4, 0},
       Ctx::kStandstill,
       open7},
      {"BEGIN with 0 repetitions",
       kDecoder,
       "680#01.07.03.00.0400.0000",
       {7, 0x01, E::kOutOfRange, 6, 0},
       Ctx::kStandstill,
       open7},
      {"LIMIT axis 3 (0..2 exist)",
       kDecoder,
       "680#20.07.03.00.10270000",
       {7, 0x20, E::kOutOfRange, 2, 3},
       Ctx::kStandstill,
       open7},
      {"LIMIT axis 0xFF",
       kDecoder,
       "680#20.07.FF.00.10270000",
       {7, 0x20, E::kOutOfRange, 2, 255},
       Ctx::kStandstill,
       open7},
      {"LIMIT quantity 3 (0 v, 1 a, 2 j)",
       kDecoder,
       "680#20.07.00.03.10270000",
       {7, 0x20, E::kOutOfRange, 3, 0},
       Ctx::kStandstill,
       open7},
      {"LIMIT of 0",
       kDecoder,
       "680#20.07.01.02.00000000",
       {7, 0x20, E::kBadLimit, 4, 1},
       Ctx::kStandstill,
       open7},
      {"CYCLE_JERK axis 3",
       kDecoder,
       "680#30.07.03.00.50C30000",
       {7, 0x30, E::kOutOfRange, 2, 3},
       Ctx::kStandstill,
       open7},
      {"CYCLE_JERK reserved byte 3 set",
       kDecoder,
       "680#30.07.00.01.50C30000",
       {7, 0x30, E::kReservedNotZero, 3, 0},
       Ctx::kStandstill,
       open7},
      {"POWER 2 (0 off, 1 on)",
       kDecoder,
       "680#46.02",
       {0, 0x46, E::kOutOfRange, 1, 2},
       Ctx::kDisabled},
      {"POWER 0xFF", kDecoder, "680#46.FF", {0, 0x46, E::kOutOfRange, 1, 255}, Ctx::kDisabled},
      {"HOLD without its job byte", kDecoder, "680#47", {0, 0x47, E::kBadLength, FF, 1}},
      {"RESUME with 3 bytes", kDecoder, "680#48.01.00", {1, 0x48, E::kBadLength, FF, 3}},
      {"OVERRIDE without its percent", kDecoder, "680#49", {0, 0x49, E::kBadLength, FF, 1}},
      {"OVERRIDE 151 % (0..150)", kDecoder, "680#49.97", {0, 0x49, E::kOutOfRange, 1, 151}},
      {"HOME axis 3 (0..2, FF = all)",
       kDecoder,
       "680#52.03",
       {0, 0x52, E::kOutOfRange, 1, 3},
       Ctx::kStandstill},

      // --- the assembler: the sequence of one job's frames ---
      {"POINT_X with no BEGIN",
       kAssembler,
       "680#10.07.0000.00000000",
       {7, 0x10, E::kNoJobOpen, 1, 0}},
      {"LIMIT with no BEGIN",
       kAssembler,
       "680#20.07.00.00.10270000",
       {7, 0x20, E::kNoJobOpen, 1, 0}},
      {"CYCLE_JERK with no BEGIN",
       kAssembler,
       "680#30.07.00.00.50C30000",
       {7, 0x30, E::kNoJobOpen, 1, 0}},
      {"COMMIT with no BEGIN", kAssembler, "680#40.07.0400.EB07", {7, 0x40, E::kNoJobOpen, 1, 0}},
      {"BEGIN with 1001 points (max_job_points = 1000)",
       kAssembler,
       "680#01.07.03.00.E903.0100",
       {7, 0x01, E::kTooManyPoints, 4, 1000},
       Ctx::kStandstill,
       open7},
      {"BEGIN with 65535 points",
       kAssembler,
       "680#01.07.03.00.FFFF.0100",
       {7, 0x01, E::kTooManyPoints, 4, 1000},
       Ctx::kStandstill,
       open7},
      {"BEGIN with 1000 points x 101 repetitions (max_job_segments = 100000)",
       kAssembler,
       "680#01.07.03.00.E803.6500",
       {7, 0x01, E::kTooManySegments, 6, 100},
       Ctx::kStandstill,
       open7},
      {"BEGIN with 4 points x 65535 repetitions",
       kAssembler,
       "680#01.07.03.00.0400.FFFF",
       {7, 0x01, E::kTooManySegments, 6, 33333}},
      {"BEGIN 5455 with 3 points",
       kAssembler,
       "680#01.07.03.00.0300.0100",
       {7, 0x01, E::kTooFewPoints, 4, 4},
       Ctx::kStandstill,
       open7},
      {"BEGIN 545 with 2 points",
       kAssembler,
       "680#01.07.02.00.0200.0100",
       {7, 0x01, E::kTooFewPoints, 4, 3}},
      {"BEGIN 434 with 2 points",
       kAssembler,
       "680#01.07.00.00.0200.0100",
       {7, 0x01, E::kTooFewPoints, 4, 3}},
      {"BEGIN 445 with 1 point",
       kAssembler,
       "680#01.07.01.00.0100.0100",
       {7, 0x01, E::kTooFewPoints, 4, 2}},
      {"POINT_Y of point 1 before its x",
       kAssembler,
       "680#11.07.0100.204E0000",
       {7, 0x11, E::kPointOutOfOrder, 0, 1},
       Ctx::kStandstill,
       open7},
      {"POINT_Z of point 1 before its x",
       kAssembler,
       "680#12.07.0100.88130000",
       {7, 0x12, E::kPointOutOfOrder, 0, 1},
       Ctx::kStandstill,
       open7},
      {"POINT_X of point 2, point 1 skipped",
       kAssembler,
       "680#10.07.0200.C0D40100",
       {7, 0x10, E::kPointOutOfOrder, 2, 1},
       Ctx::kStandstill,
       open7},
      {"POINT_X of point 3 right after BEGIN",
       kAssembler,
       "680#10.07.0300.400D0300",
       {7, 0x10, E::kPointOutOfOrder, 2, 0},
       Ctx::kStandstill,
       frames7(0)},
      {"POINT_X of point 0 again",
       kAssembler,
       "680#10.07.0000.00000000",
       {7, 0x10, E::kDuplicate, 2, 0},
       Ctx::kStandstill,
       open7},
      {"POINT_Z of point 0 again, another value",
       kAssembler,
       "680#12.07.0000.E8030000",
       {7, 0x12, E::kDuplicate, 2, 0},
       Ctx::kStandstill,
       open7},
      {"POINT_X of point 1 twice",
       kAssembler,
       "680#10.07.0100.50C30000",
       {7, 0x10, E::kDuplicate, 0, 1},
       Ctx::kStandstill,
       frames7(1, {kPoints7[1][0]})},
      {"POINT_X of point 4 in a 4-point job",
       kAssembler,
       "680#10.07.0400.00000000",
       {7, 0x10, E::kTooManyPoints, 2, 4},
       Ctx::kStandstill,
       open7},
      {"POINT_X of point 65535",
       kAssembler,
       "680#10.07.FFFF.00000000",
       {7, 0x10, E::kTooManyPoints, 2, 4},
       Ctx::kStandstill,
       open7},
      {"the same LIMIT twice",
       kAssembler,
       "680#20.07.00.00.10270000",
       {7, 0x20, E::kDuplicate, 3, 0},
       Ctx::kStandstill,
       frames7(1, {"680#20.07.00.00.10270000"})},
      {"a second x velocity LIMIT, another value",
       kAssembler,
       "680#20.07.00.00.204E0000",
       {7, 0x20, E::kDuplicate, 3, 0},
       Ctx::kStandstill,
       frames7(1, {"680#20.07.00.00.10270000"})},
      {"CYCLE_JERK for a job with 1 repetition",
       kAssembler,
       "680#30.07.00.00.50C30000",
       {7, 0x30, E::kNotCyclic, 0, 0},
       Ctx::kStandstill,
       open7},
      {"CYCLE_JERK of x twice (cyclic job 8)",
       kAssembler,
       "680#30.08.00.00.A0860100",
       {8, 0x30, E::kDuplicate, 2, 0},
       Ctx::kStandstill,
       {"680#01.08.03.00.0500.0300", "680#30.08.00.00.50C30000"}},
      {"COMMIT with only point 0 received",
       kAssembler,
       "680#40.07.0400.EB07",
       {7, 0x40, E::kMissingPoints, 2, 1},
       Ctx::kStandstill,
       open7},
      {"COMMIT with point 1 half received",
       kAssembler,
       "680#40.07.0400.EB07",
       {7, 0x40, E::kMissingPoints, 2, 1},
       Ctx::kStandstill,
       frames7(1, {kPoints7[1][0]})},
      {"COMMIT with a count of 3 for 4 points",
       kAssembler,
       "680#40.07.0300.EB07",
       {7, 0x40, E::kMissingPoints, 2, 4},
       Ctx::kStandstill,
       full7},
      {"COMMIT with a count of 5 for 4 points",
       kAssembler,
       "680#40.07.0500.EB07",
       {7, 0x40, E::kMissingPoints, 2, 4},
       Ctx::kStandstill,
       full7},
      {"COMMIT with checksum 0",
       kAssembler,
       "680#40.07.0400.0000",
       {7, 0x40, E::kBadChecksum, 4, 0x07EB},
       Ctx::kStandstill,
       full7},
      {"COMMIT with the checksum off by one",
       kAssembler,
       "680#40.07.0400.EC07",
       {7, 0x40, E::kBadChecksum, 4, 0x07EB},
       Ctx::kStandstill,
       full7},
      {"COMMIT after a lost frame (point 2 y never arrived)",
       kAssembler,
       "680#40.07.0400.EB07",
       {7, 0x40, E::kMissingPoints, 2, 2},
       Ctx::kStandstill,
       frames7(2, {kPoints7[2][0]})},
      {"second sender: BEGIN job 8 while job 7 is assembled",
       kAssembler,
       "680#01.08.03.00.0400.0100",
       {8, 0x01, E::kOtherJobOpen, 1, 7},
       Ctx::kStandstill,
       open7},
      {"second sender: POINT_X of job 8",
       kAssembler,
       "680#10.08.0100.50C30000",
       {8, 0x10, E::kOtherJobOpen, 1, 7},
       Ctx::kStandstill,
       open7},
      {"second sender: LIMIT of job 8",
       kAssembler,
       "680#20.08.00.00.10270000",
       {8, 0x20, E::kOtherJobOpen, 1, 7},
       Ctx::kStandstill,
       open7},
      {"second sender: CYCLE_JERK of job 8",
       kAssembler,
       "680#30.08.00.00.50C30000",
       {8, 0x30, E::kOtherJobOpen, 1, 7},
       Ctx::kStandstill,
       open7},
      {"second sender: COMMIT of job 8",
       kAssembler,
       "680#40.08.0400.EB07",
       {8, 0x40, E::kOtherJobOpen, 1, 7},
       Ctx::kStandstill,
       full7},
      {"BEGIN with `bus_jobs = false`",
       kAccess,
       kBegin7,
       {7, 0x01, E::kBusJobsDisabled, 0, 0},
       Ctx::kStandstill,
       {},
       0,
       "bus_jobs",
       "bus_jobs = false"},
      {"START with `bus_jobs = false`",
       kAccess,
       "680#41.01",
       {1, 0x41, E::kBusJobsDisabled, 0, 0},
       Ctx::kPlanning,
       {},
       0,
       "bus_jobs",
       "bus_jobs = false"},
      {"POWER on with `bus_jobs = false`",
       kAccess,
       "680#46.01",
       {0, 0x46, E::kBusJobsDisabled, 0, 0},
       Ctx::kDisabled,
       {},
       0,
       "bus_jobs",
       "bus_jobs = false"},
      {"RESET in ErrorStop with `bus_jobs = false`",
       kAccess,
       "680#44",
       {0, 0x44, E::kBusJobsDisabled, 0, 0},
       Ctx::kErrorStop,
       {},
       0,
       "bus_jobs",
       "bus_jobs = false"},
      {"POWER on, not in the allow list",
       kAccess,
       "680#46.01",
       {0, 0x46, E::kNotAllowed, 0, 0},
       Ctx::kDisabled,
       {},
       0,
       "bus_commands",
       "bus_commands = [\"status\", \"stop\", \"abort\"]"},
      {"ABORT of job 1 while it moves, not in the allow list",
       kAccess,
       "680#43.01",
       {1, 0x43, E::kNotAllowed, 0, 0},
       Ctx::kMoving,
       {},
       0,
       "bus_commands",
       "bus_commands = [\"status\", \"stop\"]"},
      {"POINT_X of job 7, jobs not in the allow list",
       kAccess,
       "680#10.07.0000.00000000",
       {7, 0x10, E::kNotAllowed, 0, 0},
       Ctx::kStandstill,
       {},
       0,
       "bus_commands",
       "bus_commands = [\"start\", \"stop\", \"abort\", \"reset\", \"status\", \"power\"]"},

      // --- the machine check at COMMIT: soft limits, machine limits, caps ---
      {"job 7 with 100 repetitions, at least 88.9 s (max_job_duration_s = 60)",
       kMachine,
       "",
       {7, 0x40, E::kJobTooLong, FF, 67},
       Ctx::kStandstill,
       frames7_begin("680#01.07.03.00.0400.6400"),
       7,
       "max_job_duration_s",
       "max_job_duration_s = 60"},
      {"point 3 x = 400.001 mm (x soft limits 0..400)",
       kMachine,
       "",
       {7, 0x40, E::kOutsideWorkspace, 0, 3},
       Ctx::kStandstill,
       frames7_with(3, 0, "680#10.07.0300.811A0600"),
       7},
      {"point 2 y = -0.001 mm (y soft limits 0..300)",
       kMachine,
       "",
       {7, 0x40, E::kOutsideWorkspace, 1, 2},
       Ctx::kStandstill,
       frames7_with(2, 1, "680#11.07.0200.FFFFFFFF"),
       7},
      {"point 1 z = 120.001 mm (z soft limits -20..120)",
       kMachine,
       "",
       {7, 0x40, E::kOutsideWorkspace, 2, 1},
       Ctx::kStandstill,
       frames7_with(1, 2, "680#12.07.0100.C1D40100"),
       7},
      {"point 3 z = -20.001 mm",
       kMachine,
       "",
       {7, 0x40, E::kOutsideWorkspace, 2, 3},
       Ctx::kStandstill,
       frames7_with(3, 2, "680#12.07.0300.DFB1FFFF"),
       7},
      {"point 0 x = -2147483.648 mm (the smallest i32)",
       kMachine,
       "",
       {7, 0x40, E::kOutsideWorkspace, 0, 0},
       Ctx::kStandstill,
       frames7_with(0, 0, "680#10.07.0000.00000080"),
       7},
      {"point 3 y = 2147483.647 mm (the largest i32)",
       kMachine,
       "",
       {7, 0x40, E::kOutsideWorkspace, 1, 3},
       Ctx::kStandstill,
       frames7_with(3, 1, "680#11.07.0300.FFFFFF7F"),
       7},
      {"LIMIT x velocity 225.01 mm/s (machine 225)",
       kMachine,
       "",
       {7, 0x40, E::kAboveMachineLimit, 0, 0},
       Ctx::kStandstill,
       frames7(4, {"680#20.07.00.00.E5570000"}),
       7},
      {"LIMIT y acceleration 2400.01 mm/s^2 (machine 2400)",
       kMachine,
       "",
       {7, 0x40, E::kAboveMachineLimit, 1, 1},
       Ctx::kStandstill,
       frames7(4, {"680#20.07.01.01.81A90300"}),
       7},
      {"LIMIT z jerk 42949672.95 mm/s^3 (the largest u32)",
       kMachine,
       "",
       {7, 0x40, E::kAboveMachineLimit, 2, 2},
       Ctx::kStandstill,
       frames7(4, {"680#20.07.02.02.FFFFFFFF"}),
       7},
      {"LIMIT x velocity 150 mm/s, machine x velocity [-100, 225]",
       kMachine,
       "",
       {7, 0x40, E::kAboveMachineLimit, 0, 0},
       Ctx::kStandstill,
       frames7(4, {"680#20.07.00.00.983A0000"}),
       7,
       "velocity = 225        # mm/s",
       "velocity = [-100, 225]"},

      // --- the state machine: jobs, queue and states ---
      {"BEGIN with the id of the job moving",
       kStateMachine,
       "680#01.01.03.00.0400.0100",
       {1, 0x01, E::kDuplicate, 1, 1},
       Ctx::kMoving},
      {"BEGIN with the id of a queued job",
       kStateMachine,
       "680#01.03.03.00.0400.0100",
       {3, 0x01, E::kDuplicate, 1, 3},
       Ctx::kQueueFull},
      {"COMMIT while the drives are off (Disabled)",
       kStateMachine,
       "",
       {7, 0x40, E::kWrongState, FF, 0},
       Ctx::kDisabled,
       full7,
       7},
      {"COMMIT with 4 jobs queued (job_queue = 4)",
       kStateMachine,
       "",
       {7, 0x40, E::kQueueFull, FF, 4},
       Ctx::kQueueFull,
       full7,
       7},
      {"BEGIN in ErrorStop",
       kStateMachine,
       kBegin7,
       {7, 0x01, E::kWrongState, FF, 6},
       Ctx::kErrorStop},
      {"POINT_X in ErrorStop",
       kStateMachine,
       kPoints7[0][0],
       {7, 0x10, E::kWrongState, FF, 6},
       Ctx::kErrorStop},
      {"START before the plan is ready",
       kStateMachine,
       "680#41.01",
       {1, 0x41, E::kNotPlanned, 1, 1},
       Ctx::kPlanning},
      {"START of a queued job while another moves",
       kStateMachine,
       "680#41.02",
       {2, 0x41, E::kWrongState, FF, 3},
       Ctx::kQueueFull},
      {"START of a job nobody committed",
       kStateMachine,
       "680#41.09",
       {9, 0x41, E::kUnknownJob, 1, 9}},
      {"START while the drives are off",
       kStateMachine,
       "680#41.09",
       {9, 0x41, E::kWrongState, FF, 0},
       Ctx::kDisabled},
      {"START in ErrorStop",
       kStateMachine,
       "680#41.01",
       {1, 0x41, E::kWrongState, FF, 6},
       Ctx::kErrorStop},
      {"second sender: ABORT of its job 8 while job 7 is assembled",
       kStateMachine,
       "680#43.08",
       {8, 0x43, E::kUnknownJob, 1, 8},
       Ctx::kStandstill,
       open7},
      {"STOP of a job that does not move (job 1 moves)",
       kStateMachine,
       "680#42.09",
       {9, 0x42, E::kUnknownJob, 1, 9},
       Ctx::kMoving},
      {"STOP while the drives are off",
       kStateMachine,
       "680#42.00",
       {0, 0x42, E::kWrongState, FF, 0},
       Ctx::kDisabled},
      {"RESET while a job moves",
       kStateMachine,
       "680#44",
       {0, 0x44, E::kWrongState, FF, 3},
       Ctx::kMoving},
      {"POWER off while a job moves",
       kStateMachine,
       "680#46.00",
       {0, 0x46, E::kWrongState, FF, 3},
       Ctx::kMoving},
      {"POWER on in ErrorStop (RESET first)",
       kStateMachine,
       "680#46.01",
       {0, 0x46, E::kWrongState, FF, 6},
       Ctx::kErrorStop},
      {"POWER on while a drive is not configured yet (STATUS WaitingForDrives, axis z)",
       kStateMachine,
       "680#46.01",
       {0, 0x46, E::kDrivesMissing, FF, 4},
       Ctx::kWaitingForDrives},
      {"HOLD while no job moves", kStateMachine, "680#47.00", {0, 0x47, E::kNotMoving, FF, 1}},
      {"HOLD of another job than the moving one",
       kStateMachine,
       "680#47.09",
       {9, 0x47, E::kUnknownJob, 1, 9},
       Ctx::kMoving},
      {"RESUME while nothing is held",
       kStateMachine,
       "680#48.00",
       {0, 0x48, E::kNotHeld, FF, 3},
       Ctx::kMoving},
      {"RESUME of another job than the held one",
       kStateMachine,
       "680#48.09",
       {9, 0x48, E::kNotHeld, 1, 9},
       Ctx::kMoving,
       {"680#47.01"}},
      {"START while a job is held",
       kStateMachine,
       "680#41.01",
       {1, 0x41, E::kWrongState, FF, 8},
       Ctx::kMoving,
       {"680#47.01"}},
      {"POWER off while a job is held",
       kStateMachine,
       "680#46.00",
       {0, 0x46, E::kWrongState, FF, 8},
       Ctx::kMoving,
       {"680#47.01"}},
      {"HOME with the drives off (POWER on first)",
       kStateMachine,
       "680#52.FF",
       {0, 0x52, E::kWrongState, FF, 0},
       Ctx::kDisabled},
      {"HOME while a job is planned",
       kStateMachine,
       "680#52.FF",
       {0, 0x52, E::kWrongState, FF, 2},
       Ctx::kPlanning},
      {"HOME while a job moves",
       kStateMachine,
       "680#52.00",
       {0, 0x52, E::kWrongState, FF, 3},
       Ctx::kMoving},
      {"HOME in ErrorStop (RESET first)",
       kStateMachine,
       "680#52.FF",
       {0, 0x52, E::kWrongState, FF, 6},
       Ctx::kErrorStop},
      {"COMMIT while x must be homed and is not",
       kStateMachine,
       "",
       {7, 0x40, E::kNotHomed, FF, 1},
       Ctx::kStandstill,
       full7,
       7,
       "offset_counts = 0",
       "require_homing = true"},
      // --- jog (docs/jog.md) ---
      {"JOG with 7 bytes", kDecoder, "680#50.00.00.E8030000", {0, 0x50, E::kBadLength, FF, 7}},
      {"JOG of axis 3 (0..2)",
       kDecoder,
       "680#50.03.00.E8030000.00",
       {0, 0x50, E::kOutOfRange, 1, 3}},
      {"JOG with a flag bit set (every bit reserved)",
       kDecoder,
       "680#50.00.01.E8030000.00",
       {0, 0x50, E::kReservedNotZero, 2, 0}},
      {"JOG with its reserved byte 7 set",
       kDecoder,
       "680#50.00.00.E8030000.01",
       {0, 0x50, E::kReservedNotZero, 7, 0}},
      {"JOG faster than 10 m/s (the frame's range)",
       kDecoder,
       "680#50.00.00.41420F00.00",
       {0, 0x50, E::kOutOfRange, 3, 0}},
      {"JOG with the drives off (POWER on first)",
       kStateMachine,
       "680#50.00.00.E8030000.00",
       {0, 0x50, E::kWrongState, FF, 0},
       Ctx::kDisabled},
      {"JOG while a job is planned",
       kStateMachine,
       "680#50.00.00.E8030000.00",
       {0, 0x50, E::kWrongState, FF, 2},
       Ctx::kPlanning},
      {"JOG while a job moves",
       kStateMachine,
       "680#50.00.00.E8030000.00",
       {0, 0x50, E::kWrongState, FF, 3},
       Ctx::kMoving},
      {"JOG in ErrorStop (RESET first)",
       kStateMachine,
       "680#50.00.00.E8030000.00",
       {0, 0x50, E::kWrongState, FF, 6},
       Ctx::kErrorStop},
      {"JOG at 226 mm/s, above x's machine velocity (225)",
       kStateMachine,
       "680#50.00.00.48580000.00",
       {0, 0x50, E::kAboveMachineLimit, 3, 0}},
      {"JOG of x at -10 mm/s while x stands at its min_mm (0)",
       kStateMachine,
       "680#50.00.00.18FCFFFF.00",
       {0, 0x50, E::kOutsideSoftLimits, 1, 0}},
      {"JOG of x while x must be homed and is not",
       kStateMachine,
       "680#50.00.00.E8030000.00",
       {0, 0x50, E::kNotHomed, FF, 1},
       Ctx::kStandstill,
       {},
       0,
       "offset_counts = 0",
       "require_homing = true"},
      {"JOG of y while x jogs",
       kStateMachine,
       "680#50.01.00.E8030000.00",
       {0, 0x50, E::kWrongState, 1, 9},
       Ctx::kJogging},
      {"JOG after a jog the dead-man stopped, before a JOG 0",
       kStateMachine,
       "680#50.00.00.E8030000.00",
       {0, 0x50, E::kJogNotReleased, FF, 2},
       Ctx::kJogStopped},
      // --- jog by distance (JOG_DISTANCE, docs/jog.md) ---
      {"JOG_DISTANCE with 7 bytes",
       kDecoder,
       "680#51.00.E8030000.F4",
       {0, 0x51, E::kBadLength, FF, 7}},
      {"JOG_DISTANCE of axis 3 (0..2)",
       kDecoder,
       "680#51.03.E8030000.F401",
       {0, 0x51, E::kOutOfRange, 1, 3}},
      {"JOG_DISTANCE by 0 um",
       kDecoder,
       "680#51.00.00000000.F401",
       {0, 0x51, E::kOutOfRange, 2, 0}},
      {"JOG_DISTANCE at velocity 0",
       kDecoder,
       "680#51.00.E8030000.0000",
       {0, 0x51, E::kOutOfRange, 6, 0}},
      {"JOG_DISTANCE at 225.1 mm/s, above x's machine velocity (225)",
       kStateMachine,
       "680#51.00.E8030000.CB08",
       {0, 0x51, E::kAboveMachineLimit, 6, 0}},
      {"JOG_DISTANCE of x by -1 mm from its min_mm (0): the end beyond it",
       kStateMachine,
       "680#51.00.18FCFFFF.F401",
       {0, 0x51, E::kOutsideSoftLimits, 2, 0}},
      {"JOG_DISTANCE while a job moves",
       kStateMachine,
       "680#51.00.E8030000.F401",
       {0, 0x51, E::kWrongState, FF, 3},
       Ctx::kMoving},
      {"JOG_DISTANCE of x while x must be homed and is not",
       kStateMachine,
       "680#51.00.E8030000.F401",
       {0, 0x51, E::kNotHomed, FF, 1},
       Ctx::kStandstill,
       {},
       0,
       "offset_counts = 0",
       "require_homing = true"},
      {"JOG_DISTANCE of x while x jogs by velocity",
       kStateMachine,
       "680#51.00.E8030000.F401",
       {0, 0x51, E::kWrongState, FF, 9},
       Ctx::kJogging},
      {"JOG_DISTANCE after a jog the dead-man stopped, before a JOG 0",
       kStateMachine,
       "680#51.00.E8030000.F401",
       {0, 0x51, E::kJogNotReleased, FF, 2},
       Ctx::kJogStopped},
      {"COMMIT while an axis jogs",
       kStateMachine,
       "",
       {7, 0x40, E::kWrongState, FF, 9},
       Ctx::kJogging,
       full7,
       7},
      {"START while an axis jogs",
       kStateMachine,
       "680#41.01",
       {1, 0x41, E::kWrongState, FF, 9},
       Ctx::kJogging},
      {"HOME while an axis jogs",
       kStateMachine,
       "680#52.FF",
       {0, 0x52, E::kWrongState, FF, 9},
       Ctx::kJogging},
  };
}

// The planner's refusal as the runtime maps it (daemon/runtime/controller.cpp, plan_error).
ProtocolError plan_code(gantry::ErrorCode e) {
  switch (e) {
    case gantry::ErrorCode::kInfeasible:
      return ProtocolError::kPlanInfeasible;
    case gantry::ErrorCode::kOutsideWorkspace:
      return ProtocolError::kOutsideWorkspace;
    default:
      return ProtocolError::kPlanFailed;
  }
}

Rows bus_rows() {
  Rows rows;
  for (const auto& c : bus_cases()) rows.push_back(run_bus_case(c));
  const config::Config cfg = parsed(example_text());

  {  // A job committed while another moves is queued, not started.
    SCOPED_TRACE("commit while moving");
    Rig r(cfg);
    enter(r, Ctx::kMoving);
    for (const auto& f : frames7(4)) r.send(f);
    const std::size_t actions = r.all_actions().size();
    const can::Frame commit = r.commit_frame(7, 4);
    const Rig::Step s = r.send(commit);
    EXPECT_EQ(s.replies.size(), 1u);
    EXPECT_EQ(reply_of(s.replies.at(0)), protocol::Reply(protocol::Accepted{7, 0x40, 1}));
    EXPECT_EQ(r.all_actions().size(), actions);  // nothing planned or started for it
    EXPECT_EQ(r.group().state(), State::kDiscreteMotion);
    EXPECT_EQ(r.group().current_job(), 1);
    EXPECT_EQ(r.group().queued(), 1);
    const Rig::Step done = r.absorb(r.group().on_motion_done(1, 2'000'000'000));
    EXPECT_EQ(
        std::count(done.actions.begin(), done.actions.end(), motion::Action{ActionKind::kPlan, 7}),
        1);  // planned once job 1 is done
    rows.push_back(
        {"a job committed while job 1 moves: " + code_span(commit_text(commit)), kStateMachine,
         seen(s.replies.at(0)) + ": queued behind job 1 (1 ahead), planned when it ends"});
  }
  {  // Two senders with one id: the second BEGIN starts job 7 over, then the first sender goes on.
    struct TwoSendersCase {
      std::string what;
      int points_first;   // complete via points the first sender sent before the second BEGIN
      std::string frame;  // the first sender's next frame; empty: its COMMIT
    };
    const TwoSendersCase cases[] = {
        {"second sender's BEGIN 7 after points 0 and 1 of job 7; then the first sender's point 2 x",
         2, "680#10.07.0200.C0D40100"},
        {"second sender's BEGIN 7 after every point of job 7; then the first sender's COMMIT", 4,
         ""},
    };
    for (const auto& c : cases)
      [&] {
        SCOPED_TRACE(c.what);
        Rig r(cfg);
        enter(r, Ctx::kStandstill);
        for (const auto& f : frames7(c.points_first)) r.send(f);
        const can::Frame first_commit = r.commit_frame(7, 4);
        ASSERT_FALSE(is_rejected(r.send(kBegin7).replies));  // the second sender
        const can::Frame f = c.frame.empty() ? first_commit : frame_of(c.frame);
        const std::string shown = c.frame.empty() ? commit_text(f) : c.frame;
        const Rig::Step s = r.send(f);
        ASSERT_EQ(s.replies.size(), 1u);
        auto rep = reply_of(s.replies[0]);
        ASSERT_TRUE(rep && std::holds_alternative<protocol::Rejected>(*rep));
        EXPECT_EQ(std::get<protocol::Rejected>(*rep).code, ProtocolError::kTwoSenders);
        EXPECT_TRUE(s.actions.empty());
        EXPECT_FALSE(r.group().assembler().open());     // the job is dropped
        const Rig::Step next = r.send(kPoints7[0][0]);  // the second sender's point 0 x
        ASSERT_EQ(next.replies.size(), 1u);
        rep = reply_of(next.replies[0]);
        ASSERT_TRUE(rep && std::holds_alternative<protocol::Rejected>(*rep));
        EXPECT_EQ(std::get<protocol::Rejected>(*rep).code, ProtocolError::kNoJobOpen);
        r.prove_usable(c.what);
        rows.push_back({c.what + ": " + code_span(shown), kAssembler,
                        seen(s.replies[0]) + "; job 7 is dropped, the second sender's next frame "
                                             "is refused no_job_open"});
      }();
  }
  {  // A frame on another id is not for the daemon.
    Rig r(cfg);
    enter(r, Ctx::kStandstill);
    const Snapshot before = r.snapshot();
    const Rig::Step s = r.send("682#01.07.03.00.0400.0100");
    EXPECT_TRUE(s.replies.empty());
    EXPECT_TRUE(s.actions.empty());
    EXPECT_EQ(r.snapshot(), before);
    r.prove_usable("other id");
    rows.push_back({"BEGIN on 0x682 (not the command id): `682#01.07.03.00.0400.0100`",
                    kStateMachine, "ignored: no reply, nothing changes"});
  }

  // Cyclic jobs the machine check lets through and the planner refuses: PLAN_RESULT, nothing moves
  // although BEGIN asked to start as soon as planned.
  struct PlannerCase {
    std::string what;
    std::vector<double> last;  // the last via point
    double cycle_jerk_x;
    ProtocolError want;
  };
  const PlannerCase planner_cases[] = {
      {"cyclic job 8 (3 repetitions, start when planned), CYCLE_JERK x = 21474836.47 mm/s^3 "
       "(the largest i32; machine jerk 2400)",
       {0, 0, 0},
       21474836.47,
       ProtocolError::kPlanInfeasible},
      {"cyclic job 8 (3 repetitions, start when planned) whose last via point is not its first",
       {200, 100, 0},
       0.0,
       ProtocolError::kPlanFailed},
  };
  for (const auto& c : planner_cases)
    [&] {  // a lambda, so that ASSERT ends this case only
      SCOPED_TRACE(c.what);
      Rig r(cfg);
      enter(r, Ctx::kStandstill);
      Job job = session_job();
      job.request.via_points.conservativeResize(5, 3);
      for (int a = 0; a < 3; ++a) job.request.via_points(4, a) = c.last[a];
      job.request.repetitions = 3;
      job.request.cycle_jerk = {c.cycle_jerk_x, 0.0, 0.0};
      const auto frames = job_frames(job, 8, true);
      for (std::size_t i = 0; i + 1 < frames.size(); ++i) r.send(frames[i]);
      const Rig::Step s = r.send(frames.back());
      ASSERT_FALSE(s.replies.empty());
      EXPECT_EQ(reply_of(s.replies[0]), protocol::Reply(protocol::Accepted{8, 0x40, 0}));
      ASSERT_EQ(
          std::count(s.actions.begin(), s.actions.end(), motion::Action{ActionKind::kPlan, 8}), 1);
      ASSERT_TRUE(r.planned().has_value());
      auto plan = plan_time_optimal(r.planned()->request);  // what the planner thread is given
      ASSERT_FALSE(plan.is_ok());
      const ProtocolError code = plan_code(plan.error().code);
      EXPECT_EQ(code, c.want) << plan.error().message;
      const Rig::Step p =
          r.absorb(r.group().on_plan_done(8, motion::PlanOutcome{code, 0.0, false}));
      ASSERT_EQ(p.replies.size(), 1u);
      EXPECT_EQ(reply_of(p.replies[0]), protocol::Reply(protocol::PlanResult{8, c.want, false, 0}));
      EXPECT_TRUE(p.actions.empty());  // no START of its own
      EXPECT_EQ(r.group().state(), State::kStandstill);
      EXPECT_EQ(r.group().current_job(), 0);
      EXPECT_EQ(r.group().status().last_error, c.want);
      r.prove_usable(c.what);
      rows.push_back({c.what, "planner (PLAN_RESULT)",
                      "COMMIT accepted; " + seen(p.replies[0]) +
                          "; the daemon logs: " + plan.error().message});
    }();

  {  // A job whose lower bound fits the duration cap but whose plan does not: PLAN_RESULT.
    const std::string line = "max_job_duration_s = 5";
    const config::Config capped = parsed(edit(example_text(), "max_job_duration_s", line).text);
    const std::string what =
        "cyclic job 8 (the session's points and back, 2 repetitions, start when planned) with "
        "`max_job_duration_s = 5`";
    [&] {
      SCOPED_TRACE(what);
      Rig r(capped);
      enter(r, Ctx::kStandstill);
      Job job = session_job();
      job.request.via_points.conservativeResize(5, 3);
      job.request.via_points.row(4).setZero();
      job.request.repetitions = 2;
      const protocol::JobCaps& caps = r.machine().caps;
      const double shortest =
          protocol::shortest_duration(protocol::request_for_machine(job, r.machine()));
      ASSERT_LT(shortest, caps.max_duration_s);  // COMMIT's lower bound lets it through
      const auto frames = job_frames(job, 8, true);
      for (std::size_t i = 0; i + 1 < frames.size(); ++i) r.send(frames[i]);
      const Rig::Step s = r.send(frames.back());
      ASSERT_FALSE(s.replies.empty());
      EXPECT_EQ(reply_of(s.replies[0]), protocol::Reply(protocol::Accepted{8, 0x40, 0}));
      ASSERT_TRUE(r.planned().has_value());
      auto plan = plan_time_optimal(r.planned()->request);
      ASSERT_TRUE(plan.is_ok()) << plan.error().message;
      // What the runtime does with the plan (daemon/runtime/controller.cpp).
      auto v = protocol::check_planned_duration(plan.value().trajectory.duration(), caps);
      ASSERT_TRUE(v.has_value());
      const Rig::Step p =
          r.absorb(r.group().on_plan_done(8, motion::PlanOutcome{v->code, 0.0, false}));
      ASSERT_EQ(p.replies.size(), 1u);
      EXPECT_EQ(reply_of(p.replies[0]),
                protocol::Reply(protocol::PlanResult{8, ProtocolError::kJobTooLong, false, 0}));
      EXPECT_TRUE(p.actions.empty());
      EXPECT_EQ(r.group().state(), State::kStandstill);
      r.prove_usable(what);
      char times[96];
      std::snprintf(times, sizeof times, "COMMIT accepted (at least %.1f s); planned %.1f s; ",
                    shortest, plan.value().trajectory.duration());
      rows.push_back({what, "planner (PLAN_RESULT)",
                      times + seen(p.replies[0]) + "; the daemon logs: " + v->message});
    }();
  }

  // NaN and infinity have no frame: every field is a fixed-point integer. The sender's encoder
  // (gantryctl submit) refuses them, and anything off the grid, before a frame is sent.
  struct EncoderCase {
    std::string what;
    bool in_a_file;  // a job file can hold it (NaN and infinity it cannot: its parser refuses them)
    void (*change)(Job&);
  };
  const EncoderCase encoder_cases[] = {
      {"a via point x = NaN", false, [](Job& j) { j.request.via_points(1, 0) = std::nan(""); }},
      {"a via point z = +infinity", false,
       [](Job& j) { j.request.via_points(2, 2) = std::numeric_limits<double>::infinity(); }},
      {"a via point x = 0.0005 mm (half a micrometre)", true,
       [](Job& j) { j.request.via_points(1, 0) = 0.0005; }},
      {"a via point y = 3000000 mm (beyond the i32 position)", true,
       [](Job& j) { j.request.via_points(3, 1) = 3e6; }},
      {"an x velocity limit = +infinity", false,
       [](Job& j) {
         j.has_limits = true;
         j.request.limits = Limits::symmetric(3, 225, 2400, 2400);
         j.request.limits.axes[0].v_max = std::numeric_limits<double>::infinity();
         j.request.limits.axes[0].v_min = -std::numeric_limits<double>::infinity();
       }},
      {"a y jerk limit = NaN", false,
       [](Job& j) {
         j.has_limits = true;
         j.request.limits = Limits::symmetric(3, 225, 2400, 2400);
         j.request.limits.axes[1].j_max = std::nan("");
         j.request.limits.axes[1].j_min = std::nan("");
       }},
      {"a cycle jerk x = NaN", false,
       [](Job& j) {
         j.request.repetitions = 3;
         j.request.cycle_jerk = {std::nan(""), 0, 0};
       }},
  };
  for (const auto& c : encoder_cases) {
    Job job = session_job();
    c.change(job);
    auto frames = protocol::encode_job(job, protocol::EncodeOptions{});
    EXPECT_FALSE(frames.is_ok()) << c.what;
    if (frames.is_ok()) continue;
    rows.push_back({(c.in_a_file ? "a job file with " : "a job built by a program with ") + c.what,
                    "job encoder (gantryctl submit)",
                    code_span((c.in_a_file ? "gantryctl submit: job.toml: " : "encode_job: ") +
                              frames.error().message) +
                        ", no frame sent"});
  }
  return rows;
}

// --- job files ----------------------------------------------------------------------------------

struct FileCase {
  std::string what;
  std::string start, line;  // the change to kJobFile (start "$": appended at the end)
  std::string key;          // the key the message names
  ProtocolError machine = ProtocolError::kOk;  // kOk: the parser refuses; else the machine check
};

Rows job_file_rows() {
  const config::Config cfg = parsed(example_text());
  const std::vector<FileCase> cases = {
      {"point 1 x = `nan`", "  [ 50.0", "  [ nan,  20.0,  5.0],", "points[1][0]"},
      {"point 2 y = `inf`", "  [120.0", "  [120.0,   inf, 10.0],", "points[2][1]"},
      {"point 3 z = `-inf`", "  [200.0", "  [200.0, 100.0, -inf],", "points[3][2]"},
      {"point 1 x = `\"nan\"` (a string)", "  [ 50.0", "  [ \"nan\",  20.0,  5.0],",
       "points[1][0]"},
      {"point 1 with two coordinates", "  [ 50.0", "  [ 50.0,  20.0],", "points[1]"},
      {"`[limits]` `velocity = nan`", "$",
       "[limits]\nvelocity = nan\nacceleration = 2400\njerk = 2400", "limits.velocity"},
      {"`[limits.y]` `jerk = [-inf, 2400]`", "$",
       "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n[limits.y]\njerk = [-inf, "
       "2400]",
       "limits.y.jerk[0]"},
      {"`[start]` `velocity = [nan, 0, 0]`", "$", "[start]\nvelocity = [nan, 0, 0]",
       "start.velocity[0]"},
      {"`[end]` `acceleration = [0, inf, 0]`", "$", "[end]\nacceleration = [0, inf, 0]",
       "end.acceleration[1]"},
      {"`[cycle]` `jerk = [inf, 0, 0]`", "$", "[cycle]\nrepetitions = 3\njerk = [inf, 0, 0]",
       "cycle.jerk[0]"},
      {"`durations = [0.5, nan, 0.5]`", "$", "durations = [0.5, nan, 0.5]", "durations[1]"},
      {"`[options]` `windowed = \"sometimes\"`", "$", "[options]\nwindowed = \"sometimes\"",
       "options.windowed"},
      {"`[options]` `windowed_budget = -1`", "$", "[options]\nwindowed_budget = -1",
       "options.windowed_budget"},
      {"`[options]` `windowed_budget = 20.0`", "$", "[options]\nwindowed_budget = 20.0",
       "options.windowed_budget"},
      {"`[options]` `jerk_ramp = 0.3`", "$", "[options]\njerk_ramp = 0.3", "options.jerk_ramp"},
      {"`[options]` `jerk_ramp = 0`", "$", "[options]\njerk_ramp = 0", "options.jerk_ramp"},
      {"`[options]` `jerk_ramp = \"wide\"`", "$", "[options]\njerk_ramp = \"wide\"",
       "options.jerk_ramp"},
      {"`[[modes]]` `frequency = 0`", "$", "[[modes]]\nfrequency = 0\ndamping = 0.02",
       "modes[0].frequency"},
      {"`[[modes]]` `damping = 1.5`", "$", "[[modes]]\nfrequency = 4\ndamping = 1.5",
       "modes[0].damping"},
      {"`[[modes]]` `axes = [\"w\"]`", "$",
       "[[modes]]\nfrequency = 4\ndamping = 0.02\naxes = [\"w\"]", "modes[0].axes[0]"},
      {"`[options]` `residual_tolerance = -1`", "$", "[options]\nresidual_tolerance = -1",
       "options.residual_tolerance"},
      {"`[[modes]]` `robust = \"yes\"`", "$",
       "[[modes]]\nfrequency = 4\ndamping = 0.02\nrobust = \"yes\"", "modes[0].robust"},
      {"`[[modes]]` `band = 0.5`", "$", "[[modes]]\nfrequency = 4\ndamping = 0.02\nband = 0.5",
       "modes[0].band"},
      {"`[options]` `sensitivity_tolerance = 0`", "$", "[options]\nsensitivity_tolerance = 0",
       "options.sensitivity_tolerance"},
      {"point 3 z = 130 mm (z soft limits -20..120)", "  [200.0", "  [200.0, 100.0, 130.0],", "",
       ProtocolError::kOutsideWorkspace},
      {"point 1 x = -0.5 mm (x soft limits 0..400)", "  [ 50.0", "  [ -0.5,  20.0,  5.0],", "",
       ProtocolError::kOutsideWorkspace},
      {"`[limits]` `velocity = 300` (machine 225)", "$",
       "[limits]\nvelocity = 300\nacceleration = 2400\njerk = 2400", "",
       ProtocolError::kAboveMachineLimit},
      {"`[limits.z]` `jerk = 5000` (machine 2400)", "$",
       "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n[limits.z]\njerk = 5000", "",
       ProtocolError::kAboveMachineLimit},
      {"`[limits.x]` `acceleration = [-3000, 2400]` (machine +-2400)", "$",
       "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n[limits.x]\n"
       "acceleration = [-3000, 2400]",
       "", ProtocolError::kAboveMachineLimit},
      {
          "two axes per via point (the machine has three)",
          "points",
          "points = [[0, 0], [10, 10]]",
          "",
          ProtocolError::kWrongAxisCount,
      },
      {"`[cycle]` `repetitions = 100000` (3 x 100000 segments; max_job_segments = 100000)", "$",
       "[cycle]\nrepetitions = 100000", "", ProtocolError::kTooManySegments},
      {"1001 via points (max_job_points = 1000)", "points", many_points(1001), "",
       ProtocolError::kTooManyPoints},
  };
  Rows rows;
  for (const auto& c : cases)
    [&] {
      SCOPED_TRACE(c.what);
      std::string text;
      int line = 0;
      if (c.start == "$") {
        text = std::string(kJobFile) + c.line + "\n";
        line = 9;
      } else {
        Edited e = edit(kJobFile, c.start, c.line, c.start == "points" ? 6 : 1);
        text = e.text;
        line = e.line;
      }
      auto job = parse_job_file(text, "job.toml");
      std::string response;
      if (c.machine == ProtocolError::kOk) {
        ASSERT_FALSE(job.is_ok());
        const std::string& m = job.error().message;
        // FILE:LINE: KEY: WHAT, the line being the one with the bad value.
        EXPECT_EQ(m.rfind("job.toml:", 0), 0u) << m;
        EXPECT_NE(m.find(": " + c.key + ": "), std::string::npos) << m;
        if (c.start != "$") {
          EXPECT_EQ(m.rfind("job.toml:" + std::to_string(line) + ":", 0), 0u) << m;
        }
        response = code_span(m);
      } else {
        ASSERT_TRUE(job.is_ok()) << job.error().message;
        // gantryd --job: the same check as at COMMIT, before anything is opened (exit 1).
        auto v = protocol::check_job(job.value(), cfg.machine());
        ASSERT_TRUE(v.has_value());
        EXPECT_EQ(v->code, c.machine);
        response = code_span("job.toml: refused: " + v->message + " (" +
                             protocol::to_string(v->code) + ")") +
                   ", exit 1";
        // The state machine refuses the same job handed to it, and takes a valid one after.
        Rig r(cfg);
        enter(r, Ctx::kStandstill);
        const Snapshot before = r.snapshot();
        const Rig::Step s = r.absorb(r.group().submit(
            protocol::BusJob{1, true, protocol::request_for_machine(job.value(), r.machine())}));
        ASSERT_EQ(s.replies.size(), 1u);
        auto rep = reply_of(s.replies[0]);
        ASSERT_TRUE(rep && std::holds_alternative<protocol::Rejected>(*rep));
        EXPECT_EQ(std::get<protocol::Rejected>(*rep).code, c.machine);
        EXPECT_TRUE(s.actions.empty());
        EXPECT_EQ(r.snapshot(), before);
        r.prove_usable(c.what);
      }
      const char* where =
          c.machine == ProtocolError::kOk ? "job file parser" : "machine check (job file)";
      rows.push_back({c.what, where, response});
    }();
  return rows;
}

// --- the configuration ------------------------------------------------------------------------

std::string cell(const std::string& s) {
  std::string out;
  for (char ch : s) {
    if (ch == '|') {
      out += "\\|";
    } else if (ch == '\n') {
      out += ' ';
    } else {
      out += ch;
    }
  }
  return out;
}

std::string render(const Rows& rows) {
  std::string t = "| input | where | response |\n|---|---|---|\n";
  for (const auto& r : rows) {
    t += "| " + cell(r.input) + " | " + cell(r.where) + " | " + cell(r.response) + " |\n";
  }
  t += "\n" + std::to_string(rows.size()) + " rows.\n";
  return t;
}

TEST(BadInput, BusFrames) { EXPECT_GT(bus_rows().size(), 100u); }
TEST(BadInput, JobFiles) { EXPECT_GT(job_file_rows().size(), 10u); }
TEST(BadInput, Configuration) { EXPECT_GT(config_rows().size(), 100u); }
TEST(BadInput, GantrydStartup) { EXPECT_GT(startup_rows().size(), 5u); }
TEST(BadInput, ControlSocket) { EXPECT_GT(control_socket_rows().size(), 5u); }
TEST(BadInput, GantryctlCommandLine) { EXPECT_GT(gantryctl_rows().size(), 5u); }

TEST(BadInput, TheTableInTheDocsIsCurrent) {
  Rows rows = bus_rows();
  for (Rows more : {job_file_rows(), config_rows(), startup_rows(), owner_rows(),
                    control_socket_rows(), gantryctl_rows()}) {
    rows.insert(rows.end(), more.begin(), more.end());
  }
  const std::string table = render(rows);
  const std::string doc = read_text(kDoc);
  const auto b = doc.find(kBegin);
  const auto e = doc.find(kEnd);
  ASSERT_TRUE(b != std::string::npos && e != std::string::npos && b < e)
      << kDoc << " needs the markers " << kBegin << " and " << kEnd;
  const std::size_t from = b + std::string(kBegin).size() + 1;  // after the marker's line
  const std::string current = doc.substr(from, e - from);
  if (current == table) return;
  const char* update = std::getenv("GANTRY_UPDATE_DOCS");
  if (update && std::string(update) == "1") {
    write_text(kDoc, doc.substr(0, from) + table + doc.substr(e));
    std::printf("rewrote the table of %s (%zu rows)\n", kDoc, rows.size());
    return;
  }
  // Name the first line that differs.
  std::istringstream want(table), have(current);
  std::string w, h;
  int line = 0;
  while (true) {
    const bool more_w = static_cast<bool>(std::getline(want, w));
    const bool more_h = static_cast<bool>(std::getline(have, h));
    ++line;
    if (!more_w && !more_h) break;
    if (!more_w || !more_h || w != h) break;
  }
  ADD_FAILURE() << kDoc << " does not show what the code does (first difference at table line "
                << line << ")\n  code: " << w << "\n  page: " << h
                << "\nRegenerate it with: GANTRY_UPDATE_DOCS=1 "
                   "<build>/tests/daemon/daemon_bad_input_table_test "
                   "--gtest_filter=BadInput.TheTableInTheDocsIsCurrent";
}

}  // namespace
}  // namespace gantry::daemon
