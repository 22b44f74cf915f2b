#pragma once
// EMCY consumer: decodes a node's emergency frames (0x080 + node) into error code, error register
// and the five manufacturer bytes, and reports them as events.

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "gantry/can/frame.hpp"
#include "gantry/canopen/event.hpp"

namespace gantry::canopen {

struct EmcyMessage {
  std::uint8_t node = 0;
  std::uint16_t error_code = 0;
  std::uint8_t error_register = 0;  // object 0x1001
  std::array<std::uint8_t, 5> manufacturer{};
  std::int64_t time_ns = 0;
};

// Parses an EMCY frame; nullopt for anything else (including SYNC on 0x080).
std::optional<EmcyMessage> parse_emcy(const can::Frame& frame, std::int64_t now = 0);

// Text for a CiA 301 / CiA 402 emergency error code; falls back to the class of the code (current,
// voltage, temperature, ...) when the exact code is not in the table.
const char* emcy_error_text(std::uint16_t code);
// Names of the bits set in the error register, e.g. "generic, current".
std::string error_register_text(std::uint8_t reg);
// One line for a log: "node 2 EMCY 0x2310 (continuous over current), register 0x03 (generic,
// current), manufacturer 01 02 03 04 05".
std::string describe(const EmcyMessage& message);

class EmcyConsumer {
 public:
  explicit EmcyConsumer(std::uint8_t node_id) : node_id_(node_id) {}
  // Returns true if the frame was this node's EMCY.
  bool on_frame(const can::Frame& frame, std::int64_t now, EventSink& events);
  const std::optional<EmcyMessage>& last() const { return last_; }
  std::uint64_t count() const { return count_; }
  // True while the most recent EMCY reported an error (not the 0x0000 reset).
  bool active() const { return last_ && last_->error_code != 0; }

 private:
  std::uint8_t node_id_;
  std::optional<EmcyMessage> last_;
  std::uint64_t count_ = 0;
};

}  // namespace gantry::canopen
