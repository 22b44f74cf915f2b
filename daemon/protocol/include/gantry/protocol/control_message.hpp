#pragma once
// The framing of the local control socket (gantryd <-> gantryctl --socket, docs/security.md).
// A byte stream of messages, each an 8-byte header and a payload:
//
//   byte 0     version (1)
//   byte 1     type
//   bytes 2-3  reserved, 0
//   bytes 4-7  payload length, u32 little-endian (at most kMaxPayload)
//
// Types 1..3 carry the job protocol unchanged, so that a command through the socket gets the
// same replies as on the bus; types 16..19 carry the job trace (a request, then a header, chunks
// of rows and an end) on the same socket. Pure: bytes in, messages out.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/result.hpp"

namespace gantry::daemon::protocol {

inline constexpr std::uint8_t kControlVersion = 1;
inline constexpr std::size_t kControlHeader = 8;
inline constexpr std::size_t kMaxPayload = 1 << 20;  // room for bulk data; frames use 0..8

enum class ControlType : std::uint8_t {
  kCommand = 1,  // client -> daemon: the data bytes of one command frame (0..8)
  kReply = 2,    // daemon -> client: the data bytes of one reply frame, as on base id + 1
  kError = 3,    // daemon -> client: one line of text; the daemon closes after it
  // 16..19: the job trace (protocol/trace_message.hpp, docs/trace.md); 20..31 kept for more.
  kTraceRequest = 16,  // client -> daemon: send the trace (no payload)
  kTraceHeader = 17,   // daemon -> client: what the trace holds, then its rows
  kTraceRows = 18,     // daemon -> client: a chunk of rows
  kTraceEnd = 19,      // daemon -> client: every row was sent
};

struct ControlMessage {
  ControlType type = ControlType::kCommand;
  std::vector<std::uint8_t> payload;
  bool operator==(const ControlMessage&) const = default;
};

std::vector<std::uint8_t> encode_control(const ControlMessage& m);
// A frame's data bytes as a message of `type` (kCommand or kReply).
ControlMessage frame_message(ControlType type, const can::Frame& frame);
// The frame a kCommand / kReply message carries, sent to `id`; nothing if it does not fit one.
std::optional<can::Frame> message_frame(const ControlMessage& m, std::uint32_t id);

// Splits a byte stream into messages. A header that cannot be right (another version, reserved
// bytes set, a length above kMaxPayload) is an error from which the stream does not recover:
// the connection is to be closed.
class ControlDecoder {
 public:
  void feed(const std::uint8_t* data, std::size_t size);
  // The next complete message, if any; after an error, nothing.
  std::optional<ControlMessage> next();
  // OK until a header cannot be right; from then on kBadInput and what was wrong with it.
  const Status& status() const { return status_; }
  std::size_t buffered() const { return buffer_.size() - read_; }

 private:
  std::vector<std::uint8_t> buffer_;
  std::size_t read_ = 0;
  Status status_;
};

}  // namespace gantry::daemon::protocol
