#include "gantry/protocol/command.hpp"

#include <algorithm>
#include <cstdlib>
#include <type_traits>

namespace gantry::daemon::protocol {

namespace {

constexpr Method kMethodByCode[] = {Method::k434, Method::k445, Method::k545, Method::k5455};

bool is_point(std::uint8_t cmd) {
  return cmd >= static_cast<std::uint8_t>(CommandCode::kPointX) &&
         cmd < static_cast<std::uint8_t>(CommandCode::kPointX) + kMaxAxes;
}

// Expected data length of each command, 0 for an unknown command byte.
int expected_length(std::uint8_t cmd) {
  switch (static_cast<CommandCode>(cmd)) {
    case CommandCode::kBegin:
    case CommandCode::kPointX:
    case CommandCode::kPointY:
    case CommandCode::kPointZ:
    case CommandCode::kPointA:
    case CommandCode::kPointB:
    case CommandCode::kPointC:
    case CommandCode::kLimit:
    case CommandCode::kCycleJerk:
    case CommandCode::kJog:
    case CommandCode::kJogDistance:
      return 8;
    case CommandCode::kCommit:
      return 6;
    case CommandCode::kStart:
    case CommandCode::kStop:
    case CommandCode::kAbort:
    case CommandCode::kPower:
    case CommandCode::kHold:
    case CommandCode::kResume:
    case CommandCode::kOverride:
    case CommandCode::kHome:
      return 2;
    case CommandCode::kReset:
    case CommandCode::kStatusRequest:
      return 1;
  }
  return 0;
}

bool names_a_job(CommandCode c) {
  switch (c) {
    case CommandCode::kBegin:
    case CommandCode::kPointX:
    case CommandCode::kPointY:
    case CommandCode::kPointZ:
    case CommandCode::kPointA:
    case CommandCode::kPointB:
    case CommandCode::kPointC:
    case CommandCode::kLimit:
    case CommandCode::kCycleJerk:
    case CommandCode::kCommit:
    case CommandCode::kStart:
      return true;
    default:
      return false;  // STOP / ABORT / HOLD / RESUME take 0 as "any"; the others carry no job
  }
}

// Byte 1 is a job id in the commands that name a job (STOP and ABORT: 0 = any); in POWER it is
// the on/off byte, and an unknown command has no known layout, so their refusals name no job.
bool byte1_is_job(std::uint8_t cmd) {
  const auto c = static_cast<CommandCode>(cmd);
  return expected_length(cmd) != 0 &&
         (names_a_job(c) || c == CommandCode::kStop || c == CommandCode::kAbort ||
          c == CommandCode::kHold || c == CommandCode::kResume);
}

Rejection reject(const can::Frame& f, ProtocolError code, std::uint8_t field,
                 std::uint16_t index = 0) {
  Rejection r;
  r.command = f.len > 0 ? f.data[0] : 0;
  r.job = f.len > 1 && byte1_is_job(f.data[0]) ? f.data[1] : 0;
  r.code = code;
  r.field = field;
  r.index = index;
  return r;
}

}  // namespace

std::uint8_t method_code(Method m) {
  for (std::uint8_t i = 0; i < 4; ++i) {
    if (kMethodByCode[i] == m) return i;
  }
  return 0xFF;
}

bool is_job_frame(const Command& c) {
  return std::holds_alternative<Begin>(c) || std::holds_alternative<Point>(c) ||
         std::holds_alternative<Limit>(c) || std::holds_alternative<CycleJerk>(c) ||
         std::holds_alternative<Commit>(c);
}

std::uint8_t job_of(const Command& c) {
  return std::visit(
      [](const auto& v) -> std::uint8_t {
        if constexpr (requires { v.job; }) {
          return v.job;
        } else {
          return 0;
        }
      },
      c);
}

std::uint8_t command_byte(const Command& c) {
  return std::visit(
      [](const auto& v) -> std::uint8_t {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, Begin>) return 0x01;
        if constexpr (std::is_same_v<T, Point>) return static_cast<std::uint8_t>(0x10 + v.axis);
        if constexpr (std::is_same_v<T, Limit>) return 0x20;
        if constexpr (std::is_same_v<T, CycleJerk>) return 0x30;
        if constexpr (std::is_same_v<T, Commit>) return 0x40;
        if constexpr (std::is_same_v<T, Start>) return 0x41;
        if constexpr (std::is_same_v<T, Stop>) return 0x42;
        if constexpr (std::is_same_v<T, Abort>) return 0x43;
        if constexpr (std::is_same_v<T, Reset>) return 0x44;
        if constexpr (std::is_same_v<T, StatusRequest>) return 0x45;
        if constexpr (std::is_same_v<T, Power>) return 0x46;
        if constexpr (std::is_same_v<T, Hold>) return 0x47;
        if constexpr (std::is_same_v<T, Resume>) return 0x48;
        if constexpr (std::is_same_v<T, Override>) return 0x49;
        if constexpr (std::is_same_v<T, Home>) return 0x52;
        if constexpr (std::is_same_v<T, Jog>) return v.by_distance() ? 0x51 : 0x50;
      },
      c);
}

Decoded decode_command(const can::Frame& f, int axes) {
  if (f.rtr || f.len == 0) return reject(f, ProtocolError::kUnknownCommand, 0);
  const std::uint8_t cmd = f.data[0];
  const int want = expected_length(cmd);
  // POINT of an axis the machine does not have: as unknown as any other unused command byte.
  if (is_point(cmd) && cmd - 0x10 >= axes) {
    Rejection r = reject(f, ProtocolError::kUnknownCommand, 0);
    r.job = 0;  // an unknown command has no known layout
    return r;
  }
  if (want == 0) return reject(f, ProtocolError::kUnknownCommand, 0);
  if (f.len != want) return reject(f, ProtocolError::kBadLength, kWholeFrame, f.len);
  const auto code = static_cast<CommandCode>(cmd);
  const std::uint8_t* d = f.data.data();
  if (names_a_job(code) && d[1] == 0) return reject(f, ProtocolError::kBadJobId, 1);

  switch (code) {
    case CommandCode::kBegin: {
      Begin b;
      b.job = d[1];
      if (d[2] >= 4) return reject(f, ProtocolError::kOutOfRange, 2, d[2]);
      b.method = kMethodByCode[d[2]];
      b.flags = d[3];
      if (b.flags & ~kFlagStartWhenPlanned) return reject(f, ProtocolError::kReservedNotZero, 3);
      b.points = can::get_u16(d + 4);
      if (b.points == 0) return reject(f, ProtocolError::kOutOfRange, 4);
      b.repetitions = can::get_u16(d + 6);
      if (b.repetitions == 0) return reject(f, ProtocolError::kOutOfRange, 6);
      return Command{b};
    }
    case CommandCode::kPointX:
    case CommandCode::kPointY:
    case CommandCode::kPointZ:
    case CommandCode::kPointA:
    case CommandCode::kPointB:
    case CommandCode::kPointC: {
      Point p;
      p.job = d[1];
      p.axis = static_cast<std::uint8_t>(cmd - 0x10);
      p.index = can::get_u16(d + 2);
      p.position_um = can::get_i32(d + 4);
      return Command{p};
    }
    case CommandCode::kLimit: {
      Limit l;
      l.job = d[1];
      if (d[2] >= axes) return reject(f, ProtocolError::kOutOfRange, 2, d[2]);
      l.axis = d[2];
      if (d[3] > 2) return reject(f, ProtocolError::kOutOfRange, 3, d[2]);
      l.quantity = static_cast<Quantity>(d[3]);
      l.value = can::get_u32(d + 4);
      if (l.value == 0) return reject(f, ProtocolError::kBadLimit, 4, d[2]);
      return Command{l};
    }
    case CommandCode::kCycleJerk: {
      CycleJerk c;
      c.job = d[1];
      if (d[2] >= axes) return reject(f, ProtocolError::kOutOfRange, 2, d[2]);
      c.axis = d[2];
      if (d[3] != 0) return reject(f, ProtocolError::kReservedNotZero, 3, d[2]);
      c.value = can::get_i32(d + 4);
      return Command{c};
    }
    case CommandCode::kCommit: {
      Commit c;
      c.job = d[1];
      c.points = can::get_u16(d + 2);
      c.checksum = can::get_u16(d + 4);
      return Command{c};
    }
    case CommandCode::kStart:
      return Command{Start{d[1]}};
    case CommandCode::kStop:
      return Command{Stop{d[1]}};
    case CommandCode::kAbort:
      return Command{Abort{d[1]}};
    case CommandCode::kReset:
      return Command{Reset{}};
    case CommandCode::kStatusRequest:
      return Command{StatusRequest{}};
    case CommandCode::kPower:
      if (d[1] > 1) return reject(f, ProtocolError::kOutOfRange, 1, d[1]);
      return Command{Power{d[1] == 1}};
    case CommandCode::kHold:
      return Command{Hold{d[1]}};
    case CommandCode::kResume:
      return Command{Resume{d[1]}};
    case CommandCode::kOverride:
      if (d[1] > kMaxOverridePercent) return reject(f, ProtocolError::kOutOfRange, 1, d[1]);
      return Command{Override{d[1]}};
    case CommandCode::kHome:
      if (d[1] >= axes && d[1] != kAllAxes) return reject(f, ProtocolError::kOutOfRange, 1, d[1]);
      return Command{Home{d[1]}};
    case CommandCode::kJog: {
      if (d[1] >= axes) return reject(f, ProtocolError::kOutOfRange, 1, d[1]);
      // Every flag is reserved (a jog by distance is JOG_DISTANCE).
      if (d[2] != 0) return reject(f, ProtocolError::kReservedNotZero, 2, d[1]);
      const std::int32_t v = can::get_i32(d + 3);
      if (v > kMaxJogVelocity || v < -kMaxJogVelocity) {
        return reject(f, ProtocolError::kOutOfRange, 3, d[1]);
      }
      if (d[7] != 0) return reject(f, ProtocolError::kReservedNotZero, 7, d[1]);
      return Command{Jog{d[1], v}};
    }
    case CommandCode::kJogDistance: {
      if (d[1] >= axes) return reject(f, ProtocolError::kOutOfRange, 1, d[1]);
      const std::int32_t um = can::get_i32(d + 2);
      if (um == 0) return reject(f, ProtocolError::kOutOfRange, 2, d[1]);
      const auto speed = static_cast<std::int32_t>(can::get_u16(d + 6));
      if (speed == 0) return reject(f, ProtocolError::kOutOfRange, 6, d[1]);
      const std::int32_t v = (um < 0 ? -speed : speed) * kJogDistanceVelocityStep;
      return Command{Jog{d[1], v, um}};
    }
  }
  return reject(f, ProtocolError::kUnknownCommand, 0);
}

can::Frame encode_command(const Command& c, std::uint32_t id) {
  can::Frame f;
  f.id = id;
  std::uint8_t* d = f.data.data();
  d[0] = command_byte(c);
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, Begin>) {
          f.len = 8;
          d[1] = v.job;
          d[2] = method_code(v.method);
          d[3] = v.flags;
          can::put_u16(d + 4, v.points);
          can::put_u16(d + 6, v.repetitions);
        } else if constexpr (std::is_same_v<T, Point>) {
          f.len = 8;
          d[1] = v.job;
          can::put_u16(d + 2, v.index);
          can::put_i32(d + 4, v.position_um);
        } else if constexpr (std::is_same_v<T, Limit>) {
          f.len = 8;
          d[1] = v.job;
          d[2] = v.axis;
          d[3] = static_cast<std::uint8_t>(v.quantity);
          can::put_u32(d + 4, v.value);
        } else if constexpr (std::is_same_v<T, CycleJerk>) {
          f.len = 8;
          d[1] = v.job;
          d[2] = v.axis;
          can::put_i32(d + 4, v.value);
        } else if constexpr (std::is_same_v<T, Commit>) {
          f.len = 6;
          d[1] = v.job;
          can::put_u16(d + 2, v.points);
          can::put_u16(d + 4, v.checksum);
        } else if constexpr (std::is_same_v<T, Start> || std::is_same_v<T, Stop> ||
                             std::is_same_v<T, Abort> || std::is_same_v<T, Hold> ||
                             std::is_same_v<T, Resume>) {
          f.len = 2;
          d[1] = v.job;
        } else if constexpr (std::is_same_v<T, Power>) {
          f.len = 2;
          d[1] = v.on ? 1 : 0;
        } else if constexpr (std::is_same_v<T, Override>) {
          f.len = 2;
          d[1] = v.percent;
        } else if constexpr (std::is_same_v<T, Home>) {
          f.len = 2;
          d[1] = v.axis;
        } else if constexpr (std::is_same_v<T, Jog>) {
          f.len = 8;
          d[1] = v.axis;
          if (v.by_distance()) {
            can::put_i32(d + 2, v.distance_um);
            const auto speed = std::min<std::int64_t>(
                65535, (std::abs(std::int64_t{v.velocity}) + kJogDistanceVelocityStep / 2) /
                           kJogDistanceVelocityStep);
            can::put_u16(d + 6, static_cast<std::uint16_t>(speed));
          } else {
            d[2] = 0;
            can::put_i32(d + 3, v.velocity);
            d[7] = 0;
          }
        } else {
          f.len = 1;
        }
      },
      c);
  return f;
}

}  // namespace gantry::daemon::protocol
