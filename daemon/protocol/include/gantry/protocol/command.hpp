#pragma once
// Commands to the daemon (CAN id base + 0), one struct per command, and the stateless decoder that
// turns a frame into one of them or into a rejection naming the offending byte. Layouts, ranges
// and units: docs/job-protocol.md.

#include <array>
#include <cstdint>
#include <variant>

#include "gantry/can/frame.hpp"
#include "gantry/method.hpp"
#include "gantry/protocol/axes.hpp"
#include "gantry/protocol/rejection.hpp"

namespace gantry::daemon::protocol {

enum class CommandCode : std::uint8_t {
  kBegin = 0x01,
  kPointX = 0x10,  // 0x10 + axis
  kPointY = 0x11,
  kPointZ = 0x12,
  kPointA = 0x13,  // axes 3..5 of a machine with more than three (protocol/axes.hpp)
  kPointB = 0x14,
  kPointC = 0x15,
  kLimit = 0x20,
  kCycleJerk = 0x30,
  kCommit = 0x40,
  kStart = 0x41,
  kStop = 0x42,
  kAbort = 0x43,
  kReset = 0x44,
  kStatusRequest = 0x45,
  kPower = 0x46,
  kHold = 0x47,
  kResume = 0x48,
  kOverride = 0x49,
  kJog = 0x50,
  kJogDistance = 0x51,
  kHome = 0x52,
};

inline constexpr std::uint8_t kMaxOverridePercent = 150;
// HOME's axis byte for every axis.
inline constexpr std::uint8_t kAllAxes = 0xFF;
// JOG's flags byte: every bit is reserved (a jog by distance is its own frame, JOG_DISTANCE,
// which carries the distance and the velocity: one 8-byte frame has no room for both beside
// JOG's i32 velocity).
// The largest |velocity| a JOG frame may carry before the machine limit is looked at:
// 10 m/s in 0.01 mm/s.
inline constexpr std::int32_t kMaxJogVelocity = 1'000'000;
// JOG_DISTANCE carries its velocity as u16 in 0.1 mm/s (up to 6553.5 mm/s), and its distance as
// i32 in um (up to +-2147 m); Jog holds the velocity in JOG's 0.01 mm/s.
inline constexpr std::int32_t kJogDistanceVelocityStep = 10;

enum class Quantity : std::uint8_t { kVelocity = 0, kAcceleration = 1, kJerk = 2 };

inline constexpr std::uint8_t kFlagStartWhenPlanned = 0x01;

// Wire numbering of the methods (byte 2 of BEGIN).
std::uint8_t method_code(Method m);

struct Begin {
  std::uint8_t job = 0;
  Method method = Method::k5455;
  std::uint8_t flags = 0;  // bit 0: start as soon as planned
  std::uint16_t points = 0;
  std::uint16_t repetitions = 1;
  bool operator==(const Begin&) const = default;
};
struct Point {  // one coordinate of one via point
  std::uint8_t job = 0;
  std::uint8_t axis = 0;
  std::uint16_t index = 0;
  std::int32_t position_um = 0;
  bool operator==(const Point&) const = default;
};
struct Limit {  // a symmetric limit of one axis: |q| <= value
  std::uint8_t job = 0;
  std::uint8_t axis = 0;
  Quantity quantity = Quantity::kVelocity;
  std::uint32_t value = 0;  // 0.01 mm/s, 0.01 mm/s^2 or 0.01 mm/s^3
  bool operator==(const Limit&) const = default;
};
struct CycleJerk {  // jerk at every cycle boundary of a cyclic job, one axis
  std::uint8_t job = 0;
  std::uint8_t axis = 0;
  std::int32_t value = 0;  // 0.01 mm/s^3
  bool operator==(const CycleJerk&) const = default;
};
struct Commit {
  std::uint8_t job = 0;
  std::uint16_t points = 0;
  std::uint16_t checksum = 0;
  bool operator==(const Commit&) const = default;
};
struct Start {
  std::uint8_t job = 0;
  bool operator==(const Start&) const = default;
};
struct Stop {  // job 0: whatever moves
  std::uint8_t job = 0;
  bool operator==(const Stop&) const = default;
};
struct Abort {  // job 0: every job (assembly, queue, plan, motion)
  std::uint8_t job = 0;
  bool operator==(const Abort&) const = default;
};
struct Reset {
  bool operator==(const Reset&) const = default;
};
struct StatusRequest {
  bool operator==(const StatusRequest&) const = default;
};
struct Power {
  bool on = false;
  bool operator==(const Power&) const = default;
};

struct Hold {  // MC_Halt along the path; job 0: whatever moves
  std::uint8_t job = 0;
  bool operator==(const Hold&) const = default;
};
struct Resume {  // continue a held job; job 0: whatever is held
  std::uint8_t job = 0;
  bool operator==(const Resume&) const = default;
};
struct Override {  // MC_SetOverride: feed 0..150 % for the moving job and the later ones
  std::uint8_t percent = 100;
  bool operator==(const Override&) const = default;
};
struct Home {  // homing by the drives (CiA 402 mode 6) of one axis, or all (kAllAxes)
  std::uint8_t axis = kAllAxes;
  bool operator==(const Home&) const = default;
};

// MC_Jog: one axis at a signed velocity while JOG frames keep coming (the dead-man); with a
// distance (JOG_DISTANCE), one rest-to-rest move by it at up to |velocity|, while
// JOG_DISTANCE frames keep coming.
struct Jog {
  std::uint8_t axis = 0;
  std::int32_t velocity = 0;     // 0.01 mm/s, signed (with a distance: its sign); 0 = to rest
  std::int32_t distance_um = 0;  // JOG_DISTANCE: the move [um], signed; 0 = a JOG by velocity
  bool by_distance() const { return distance_um != 0; }
  bool operator==(const Jog&) const = default;
};

using Command = std::variant<Begin, Point, Limit, CycleJerk, Commit, Start, Stop, Abort, Reset,
                             StatusRequest, Power, Hold, Resume, Override, Home, Jog>;

// Whether the command belongs to the assembly of a job (BEGIN .. COMMIT).
bool is_job_frame(const Command& c);
// The job a command names (0 for those that name none).
std::uint8_t job_of(const Command& c);
// The command byte of a command (for replies that echo it).
std::uint8_t command_byte(const Command& c);

using Decoded = std::variant<Command, Rejection>;

// Decodes a frame received on the command id: checks the command byte, the length, every field
// range and every reserved bit. Knows nothing of the job being assembled; knows the machine's
// axis count (1..kMaxAxes): a POINT frame of an axis the machine does not have is an unknown
// command, an axis byte beyond it (LIMIT, CYCLE_JERK, HOME) is out of range, exactly as the
// 3-axis gantry's frames 0x13.. and axis bytes 3.. always were.
Decoded decode_command(const can::Frame& frame, int axes);
// For the 3-axis gantry (kGantryAxes).
inline Decoded decode_command(const can::Frame& frame) {
  return decode_command(frame, kGantryAxes);
}

// The frame of a command, sent to `id` (ProtocolIds::command()).
can::Frame encode_command(const Command& c, std::uint32_t id);

}  // namespace gantry::daemon::protocol
