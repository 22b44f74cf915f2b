#include "gantry/protocol/control_message.hpp"

#include <algorithm>

namespace gantry::daemon::protocol {

std::vector<std::uint8_t> encode_control(const ControlMessage& m) {
  const auto n = static_cast<std::uint32_t>(m.payload.size());
  std::vector<std::uint8_t> out(kControlHeader + m.payload.size(), 0);
  out[0] = kControlVersion;
  out[1] = static_cast<std::uint8_t>(m.type);
  for (int i = 0; i < 4; ++i) out[4 + i] = static_cast<std::uint8_t>(n >> (8 * i));
  std::copy(m.payload.begin(), m.payload.end(), out.begin() + kControlHeader);
  return out;
}

ControlMessage frame_message(ControlType type, const can::Frame& frame) {
  ControlMessage m;
  m.type = type;
  m.payload.assign(frame.data.begin(), frame.data.begin() + std::min<int>(frame.len, 8));
  return m;
}

std::optional<can::Frame> message_frame(const ControlMessage& m, std::uint32_t id) {
  if (m.payload.size() > 8) return std::nullopt;
  can::Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(m.payload.size());
  std::copy(m.payload.begin(), m.payload.end(), f.data.begin());
  return f;
}

void ControlDecoder::feed(const std::uint8_t* data, std::size_t size) {
  if (!status_) return;
  // Drop what was read before, so the buffer holds at most one message and a header.
  if (read_ > 0) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(read_));
    read_ = 0;
  }
  buffer_.insert(buffer_.end(), data, data + size);
}

std::optional<ControlMessage> ControlDecoder::next() {
  if (!status_ || buffered() < kControlHeader) return std::nullopt;
  const std::uint8_t* h = buffer_.data() + read_;
  if (h[0] != kControlVersion) {
    status_ = {ErrorCode::kBadInput, "control message version " + std::to_string(h[0]) +
                                         ", expected " + std::to_string(kControlVersion)};
    return std::nullopt;
  }
  if (h[2] != 0 || h[3] != 0) {
    status_ = {ErrorCode::kBadInput, "control message header: reserved bytes are not 0"};
    return std::nullopt;
  }
  const std::size_t n = std::size_t{h[4]} | std::size_t{h[5]} << 8 | std::size_t{h[6]} << 16 |
                        std::size_t{h[7]} << 24;
  if (n > kMaxPayload) {
    status_ = {ErrorCode::kBadInput, "control message of " + std::to_string(n) +
                                         " bytes, more than " + std::to_string(kMaxPayload)};
    return std::nullopt;
  }
  if (buffered() < kControlHeader + n) return std::nullopt;
  ControlMessage m;
  m.type = static_cast<ControlType>(h[1]);
  m.payload.assign(h + kControlHeader, h + kControlHeader + n);
  read_ += kControlHeader + n;
  return m;
}

}  // namespace gantry::daemon::protocol
